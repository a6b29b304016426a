"""Cheap, vectorized distance lower bounds for every collision pair, and per-pair motion bounds.

Every collision geometry is covered by a few spheres (a mesh: its triangles split
into clusters by recursive median cuts of their centroids, each cluster's vertices
inside one sphere; a box or cylinder: slabs along its longest axis). Boxes and
cylinders are also kept as exact solids. For a pair, the lower bound of the
distance is the smallest of

* sphere vs sphere: ``|c_a - c_b| - r_a - r_b`` (both sides covered by spheres), or
* sphere vs solid: the exact distance from a sphere centre to the box / cylinder
  minus the sphere radius (the primitive side is exact),

computed for all pairs at once with numpy from the joint placements (one forward
kinematics). A positive bound proves the pair free; a bound <= 0 proves nothing and
the caller falls back to coal (whose ``distance_lower_bound`` is tighter).
Geometries of other types (planes, octrees...) get ``-inf``: always coal.

:meth:`SphereBounds.motion_matrix` gives, per pair, how far the two bodies can move
relative to each other per unit of each velocity coordinate (HPP's continuous
validation bound): joint ``i`` moves a point of body ``a`` by at most
``|dq_i| * (distance from joint i to the point)``, bounded by the chain of link
offsets from joint ``i`` to the body plus the body's radius about its joint; the
joints that are ancestors of both bodies move them together and count 0. Grasped
objects move with their gripper's joint (radius: the gripper frame offset plus the
object's radius about any of its handles); other objects do not move.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pinocchio as pin

_ANALYTIC = ("box", "cylinder")

#: Spheres covering one mesh (its triangles clustered by median cuts).
MESH_SPHERES = 8


def _cluster(tri_vertices: np.ndarray, count: int) -> list[np.ndarray]:
    """Split triangles (T x 3 x 3) into ``count`` clusters by median cuts of their centroids."""
    groups = [np.arange(len(tri_vertices))]
    while len(groups) < count:
        groups.sort(key=len)
        biggest = groups.pop()
        if len(biggest) < 2:
            groups.append(biggest)
            break
        centroids = tri_vertices[biggest].mean(axis=1)
        axis = int(np.argmax(np.ptp(centroids, axis=0)))
        order = biggest[np.argsort(centroids[:, axis], kind="stable")]
        half = len(order) // 2
        groups += [order[:half], order[half:]]
    return [tri_vertices[g].reshape(-1, 3) for g in groups if len(g)]


def _bounding_sphere(points: np.ndarray) -> tuple[np.ndarray, float]:
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    return centre, float(np.sqrt(((points - centre) ** 2).sum(axis=1).max()))


def _slabs(half: np.ndarray, count: int) -> list[tuple[np.ndarray, float]]:
    """Spheres covering a box of half extents ``half``: ``count`` slabs along its longest axis."""
    axis = int(np.argmax(half))
    out = []
    for k in range(count):
        centre = np.zeros(3)
        centre[axis] = -half[axis] + (2 * k + 1) * half[axis] / count
        slab = half.copy()
        slab[axis] = half[axis] / count
        out.append((centre, float(np.linalg.norm(slab))))
    return out


def geometry_spheres(geometry, mesh_spheres: int = 8):
    """(kind, spheres [(centre, radius)] in the geometry frame, solid parameters) of a coal
    geometry."""
    name = type(geometry).__name__
    swept = float(geometry.getSweptSphereRadius()) \
        if hasattr(geometry, "getSweptSphereRadius") else 0.0
    if name == "Box":
        half = np.asarray(geometry.halfSide, dtype=float)
        count = int(min(8, max(1, math.ceil(half.max() / max(half.min(), 1e-9) - 1e-9))))
        spheres = [(c, r + swept) for c, r in _slabs(half, count)]
        return "box", spheres, half + swept
    if name == "Cylinder":
        r, hl = float(geometry.radius), float(geometry.halfLength)
        count = int(min(8, max(1, math.ceil(hl / max(r, 1e-9) - 1e-9))))
        spheres = [(np.array([0.0, 0.0, -hl + (2 * k + 1) * hl / count]),
                    math.hypot(r, hl / count) + swept) for k in range(count)]
        return "cylinder", spheres, np.array([r + swept, hl + swept])
    if name == "Sphere":
        return "spheres", [(np.zeros(3), float(geometry.radius) + swept)], None
    if name == "Capsule":
        r, hl = float(geometry.radius), float(geometry.halfLength)
        count = int(min(8, max(1, math.ceil(hl / max(r, 1e-9)))))
        return "spheres", [(np.array([0.0, 0.0, -hl + (2 * k + 1) * hl / count]),
                            r + hl / count + swept) for k in range(count)], None
    if name.startswith("BVHModel") and geometry.num_tris > 0:
        vertices = np.asarray(geometry.vertices(), dtype=float)
        tris = np.array([[int(t[0]), int(t[1]), int(t[2])] for t in
                         (geometry.tri_indices(i) for i in range(geometry.num_tris))])
        clusters = _cluster(vertices[tris], mesh_spheres)
        return "spheres", [(c, r + swept) for c, r in map(_bounding_sphere, clusters)], None
    if name.startswith("Convex") and hasattr(geometry, "points"):
        points = np.asarray(geometry.points(), dtype=float)
        if points.ndim == 2 and len(points):
            return "spheres", [_bounding_sphere(points)], None
    return "unknown", [], None


#: Mesh covers computed in this process, by content (:func:`_mesh_key`): the planner's and the
#: checker's sphere models of one world (each context builds its own) cover each mesh once.
_MESH_COVERS: dict[tuple, tuple] = {}


def _mesh_key(geometry_object, mesh_spheres: int) -> tuple | None:
    """What a mesh's cover is a function of: its file, scale, vertices (their bytes' digest),
    triangle count, swept radius and sphere count; None for another geometry or a mesh with no
    file (covered afresh each time)."""
    geometry = geometry_object.geometry
    name = type(geometry).__name__
    if not name.startswith("BVHModel") or not geometry_object.meshPath:
        return None
    vertices = np.ascontiguousarray(geometry.vertices(), dtype=float)
    swept = float(geometry.getSweptSphereRadius()) if hasattr(geometry, "getSweptSphereRadius") else 0.0
    return (name, geometry_object.meshPath, tuple(np.asarray(geometry_object.meshScale).tolist()),
            int(geometry.num_tris), swept, mesh_spheres, hashlib.sha1(vertices.tobytes()).hexdigest())


def object_spheres(geometry_object, mesh_spheres: int = MESH_SPHERES):
    """:func:`geometry_spheres` of a geometry object, a mesh's computed once per process (its
    triangle clustering is a Python loop over the triangles)."""
    key = _mesh_key(geometry_object, mesh_spheres)
    if key is None:
        return geometry_spheres(geometry_object.geometry, mesh_spheres)
    cover = _MESH_COVERS.get(key)
    if cover is None:
        kind, spheres, solid = geometry_spheres(geometry_object.geometry, mesh_spheres)
        for centre, _ in spheres:
            centre.setflags(write=False)  # shared by every model that covers this mesh
        cover = _MESH_COVERS[key] = (kind, spheres, solid)
    return cover


class SphereBounds:
    """Lower bounds of the distance of every collision pair of ``world``, vectorized."""

    def __init__(self, world, mesh_spheres: int | None = None):
        mesh_spheres = MESH_SPHERES if mesh_spheres is None else mesh_spheres
        self.world = world
        model, cm = world.model, world.collision_model
        self.model = model
        self.data = model.createData()
        geometries = list(cm.geometryObjects)  # each access to the C++ vector copies an object
        self.geom_joint = np.array([g.parentJoint for g in geometries], dtype=int)
        self.geom_placement = np.array([g.placement.homogeneous for g in geometries])
        kinds, solids = self._cover(geometries, mesh_spheres)
        self.pairs = [(int(p.first), int(p.second)) for p in cm.collisionPairs]
        self.n_pairs = len(self.pairs)
        self._pair_entries(kinds, solids)
        self._evaluation_layout()

    def _cover(self, geometries, mesh_spheres: int) -> tuple[list[str], list]:
        """Cover every geometry by spheres (:func:`geometry_spheres`); returns each geometry's
        kind and solid parameters. A geometry's radius is about its parent joint's origin."""
        kinds, solids, sphere_geom, centres, radii, geom_radius = [], [], [], [], [], []
        for gi, g in enumerate(geometries):
            kind, spheres, solid = object_spheres(g, mesh_spheres)
            kinds.append(kind)
            solids.append(solid)
            reach = 0.0
            for c, r in spheres:
                sphere_geom.append(gi)
                centres.append(c)
                radii.append(r)
                reach = max(reach, float(np.linalg.norm(g.placement.act(c))) + r)
            geom_radius.append(reach if spheres else math.inf)
        self.geom_radius = np.array(geom_radius)
        self.sphere_geom = np.array(sphere_geom, dtype=int)
        self.sphere_centre = np.array(centres).reshape(-1, 3)
        self.sphere_radius = np.array(radii)
        self._spheres_of = [np.flatnonzero(self.sphere_geom == gi) for gi in range(len(geometries))]
        return kinds, solids

    def _solid_and_other(self, a: int, b: int, kinds: list[str]) -> tuple[int, int] | None:
        """(the primitive side, the other side) of pair ``(a, b)`` when a side is a box or a
        cylinder (of two, the one reaching farther beyond its origin), None otherwise."""
        if kinds[a] in _ANALYTIC and kinds[b] in _ANALYTIC:
            extent_a = self.geom_radius[a] - np.linalg.norm(self.geom_placement[a][:3, 3])
            extent_b = self.geom_radius[b] - np.linalg.norm(self.geom_placement[b][:3, 3])
            return (a, b) if extent_a >= extent_b else (b, a)
        if kinds[a] in _ANALYTIC:
            return a, b
        if kinds[b] in _ANALYTIC:
            return b, a
        return None

    def _pair_entries(self, kinds: list[str], solids: list) -> None:
        """The entries of each pair: (sphere, sphere), or (sphere, box) / (sphere, cylinder) when
        a side is a primitive solid; grouped by kind, contiguous per pair. A pair with a geometry
        of unknown kind has none (its bound stays -inf)."""
        two_covers, boxes, cylinders = [], [], []  # (pair, side, other side) per kind
        for k, (a, b) in enumerate(self.pairs):
            if kinds[a] == "unknown" or kinds[b] == "unknown":
                continue
            sides = self._solid_and_other(a, b, kinds)
            if sides is None:
                two_covers.append((k, a, b))
            else:
                (boxes if kinds[sides[0]] == "box" else cylinders).append((k, *sides))
        count = np.bincount(self.sphere_geom, minlength=len(kinds))
        first = np.cumsum(count) - count  # a geometry's spheres are consecutive
        ss_pair, self.ss_a, self.ss_b = _sphere_pairs(np.array(two_covers, dtype=int).reshape(-1, 3),
                                                      first, count)
        sb_pair, self.sb_g, self.sb_s = _solid_entries(np.array(boxes, dtype=int).reshape(-1, 3),
                                                       first, count)
        sc_pair, self.sc_g, self.sc_s = _solid_entries(np.array(cylinders, dtype=int).reshape(-1, 3),
                                                       first, count)
        self.box_half = np.array([solids[g] for g in self.sb_g]).reshape(-1, 3)
        cyl = np.array([solids[g] for g in self.sc_g]).reshape(-1, 2)
        self.cyl_radius, self.cyl_half = cyl[:, 0], cyl[:, 1]
        self.ss_sum_r = self.sphere_radius[self.ss_a] + self.sphere_radius[self.ss_b]
        entry_pair = np.r_[ss_pair, sb_pair, sc_pair].astype(int)
        # entries are contiguous per pair within each kind and each pair has one kind
        if len(entry_pair):
            self._starts = np.flatnonzero(np.r_[True, entry_pair[1:] != entry_pair[:-1]])
            self._start_pair = entry_pair[self._starts]
        else:
            self._starts = self._start_pair = np.zeros(0, int)

    def _evaluation_layout(self) -> None:
        """Index arrays of :meth:`lower_bounds`: spheres in their joint's frame (homogeneous),
        the solids' placements and half extents, per entry."""
        self._joints = [int(j) for j in np.unique(self.geom_joint)]
        slot = {j: i for i, j in enumerate(self._joints)}
        self._sphere_slot = np.array([slot[int(self.geom_joint[g])] for g in self.sphere_geom],
                                     dtype=int)
        if len(self.sphere_geom):
            placements = self.geom_placement[self.sphere_geom]
            local = np.einsum("sij,sj->si", placements[:, :3, :3], self.sphere_centre) \
                + placements[:, :3, 3]
        else:
            local = np.zeros((0, 3))
        self._c_h = np.hstack([local, np.ones((len(local), 1))])
        solids = sorted(set(self.sb_g.tolist()) | set(self.sc_g.tolist()))
        solid_index = {g: i for i, g in enumerate(solids)}
        self._solid_slot = np.array([slot[int(self.geom_joint[g])] for g in solids], dtype=int)
        self._solid_placement = self.geom_placement[solids] if solids else np.zeros((0, 4, 4))
        # solid entries (boxes then cylinders): the solid and the sphere of each
        solid_of = [solid_index[g] for g in self.sb_g.tolist()] + \
            [solid_index[g] for g in self.sc_g.tolist()]
        spheres = self.sb_s.tolist() + self.sc_s.tolist()
        n_box = len(self.sb_s)
        self._is_cyl = np.r_[np.zeros(n_box, bool), np.ones(len(self.sc_s), bool)]
        half = np.zeros((3, len(spheres)))
        half[:, :n_box] = self.box_half.T
        half[0, n_box:] = self.cyl_radius
        half[1, n_box:] = np.inf  # the radial coordinate is in row 0 for a cylinder
        half[2, n_box:] = self.cyl_half
        self._solid_half = half
        self._solid_r = self.sphere_radius[np.array(spheres, dtype=int)] if spheres else np.zeros(0)
        self._entry_layout(np.array(solid_of, dtype=int), np.array(spheres, dtype=int))

    def _entry_layout(self, entry_solid: np.ndarray, entry_sphere: np.ndarray) -> None:
        """What :meth:`lower_bounds` evaluates: only the spheres some entry uses (a sphere on a
        body that no kept pair involves is never placed) and, per entry, positions into them."""
        used = np.unique(np.r_[self.ss_a, self.ss_b, entry_sphere]).astype(int)
        position = np.zeros(len(self.sphere_geom), dtype=int)
        position[used] = np.arange(len(used))
        self._used_slot = self._sphere_slot.take(used)
        self._used_centre = self._c_h.take(used, axis=0)[:, :3].copy()  # in the joint frame
        self._ss_a_used, self._ss_b_used = position.take(self.ss_a), position.take(self.ss_b)
        self._entry_solid, self._entry_sphere = entry_solid, position.take(entry_sphere)
        self._entry_half = np.ascontiguousarray(self._solid_half.T)  # (entries, 3)
        self._entry_cylinder = np.flatnonzero(self._is_cyl)

    # ---------------------------------------------------------------- evaluation

    def _joint_placements(self, q: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(self.model, self.data, q)
        oMi = self.data.oMi
        return np.array([oMi[j].homogeneous for j in self._joints])

    def lower_bounds(self, q: np.ndarray) -> np.ndarray:
        """Per pair, a lower bound of its distance at ``q`` (-inf for geometries without
        spheres).

        Only the entries the pairs use are evaluated: the used spheres' centres ``c`` are put in
        the world by their joint's placement, then per sphere-sphere entry
        ``|c_a - c_b| - r_a - r_b``, per sphere-solid entry the solid's frame coordinates
        ``R^T (c - t)`` of the centre (``(R, t)`` the solid's world placement) and its distance
        to the box / cylinder less the radius; a pair's bound is the smallest of its entries.
        """
        H = self._joint_placements(q)
        Hs = H.take(self._used_slot, axis=0)
        C = np.einsum("sij,sj->si", Hs[:, :3, :3], self._used_centre) + Hs[:, :3, 3]  # (used, 3)
        parts = []
        if len(self.ss_a):
            diff = C.take(self._ss_a_used, axis=0) - C.take(self._ss_b_used, axis=0)
            parts.append(np.sqrt(np.einsum("ei,ei->e", diff, diff)) - self.ss_sum_r)
        if len(self._solid_r):
            S = H.take(self._solid_slot, axis=0) @ self._solid_placement
            solid = self._entry_solid
            offset = C.take(self._entry_sphere, axis=0) - S[:, :3, 3].take(solid, axis=0)
            p = np.abs(np.einsum("eji,ej->ei", S[:, :3, :3].take(solid, axis=0), offset))
            cylinder = self._entry_cylinder
            if len(cylinder):  # radial distance in the first coordinate
                p[cylinder, 0] = np.sqrt(p[cylinder, 0] ** 2 + p[cylinder, 1] ** 2)
            out = np.maximum(p - self._entry_half, 0.0)
            parts.append(np.sqrt(np.einsum("ei,ei->e", out, out)) - self._solid_r)
        out = np.full(self.n_pairs, -np.inf)
        if parts:
            out[self._start_pair] = np.minimum.reduceat(np.concatenate(parts), self._starts)
        return out

    def lower_bounds_of(self, q: np.ndarray, pairs: np.ndarray) -> np.ndarray:
        """:meth:`lower_bounds` of ``pairs`` alone (aligned with ``pairs``): the same entries and
        formulas, evaluated for those pairs only (the plan checker re-bounds the few pairs whose
        earlier bound no longer covers the motion, out of thousands)."""
        begin, count, solid_entry, solid_sphere = self._subset_layout()
        pairs = np.asarray(pairs, dtype=int)
        counts = count.take(pairs)
        has = counts > 0
        with_entries, counts = pairs[has], counts[has]
        out = np.full(len(pairs), -np.inf)
        if not len(with_entries):
            return out
        first = np.r_[0, np.cumsum(counts)[:-1]]
        entries = np.repeat(begin.take(with_entries) - first, counts) + np.arange(int(counts.sum()))
        n_ss = len(self.ss_a)
        sphere_sphere = entries < n_ss
        e, i = entries[sphere_sphere], entries[~sphere_sphere] - n_ss
        # only the spheres these entries use, each placed by its joint's placement
        spheres = np.r_[self.ss_a.take(e), self.ss_b.take(e), solid_sphere.take(i)]
        mark = np.zeros(len(self.sphere_geom), dtype=bool)
        mark[spheres] = True
        used = np.flatnonzero(mark)
        where = (np.cumsum(mark) - 1).take(spheres)  # each entry's sphere among ``used``
        H = self._joint_placements(q)
        Hs = H.take(self._sphere_slot.take(used), axis=0)
        C = np.einsum("sij,sj->is", Hs[:, :3, :], self._c_h.take(used, axis=0))  # (3, used)
        a, b, c = np.split(where, [len(e), 2 * len(e)])
        values = np.empty(len(entries))
        if len(e):
            diff = C.take(a, axis=1) - C.take(b, axis=1)
            distance = np.sqrt(np.einsum("ie,ie->e", diff, diff))
            values[sphere_sphere] = distance - self.ss_sum_r.take(e)
        if len(i):
            solids = solid_entry.take(i)
            S = H.take(self._solid_slot.take(solids), axis=0) \
                @ self._solid_placement.take(solids, axis=0)
            offset = C.take(c, axis=1) - S[:, :3, 3].T  # (3, entries), world frame
            p = np.abs(np.einsum("eji,je->ie", S[:, :3, :3], offset))  # in each solid's frame
            p[0] = np.where(self._is_cyl.take(i), np.sqrt(p[0] ** 2 + p[1] ** 2), p[0])
            excess = np.maximum(p - self._solid_half.take(i, axis=1), 0.0)
            distance = np.sqrt(np.einsum("ie,ie->e", excess, excess))
            values[~sphere_sphere] = distance - self._solid_r.take(i)
        out[has] = np.minimum.reduceat(values, first)
        return out

    def coarse_lower_bounds(self, q: np.ndarray, pairs: np.ndarray) -> np.ndarray:
        """A cheaper, looser :meth:`lower_bounds_of`: one sphere per geometry (enclosing its cover
        spheres), ``|c_a - c_b| - R_a - R_b`` per pair (-inf for a geometry without spheres): a
        broad phase proving far pairs apart with one entry per pair instead of one per sphere
        pair."""
        if getattr(self, "_coarse", None) is None:
            centres = np.zeros((len(self.geom_joint), 4))
            centres[:, 3] = 1.0
            radii = np.full(len(self.geom_joint), np.inf)
            if len(self.sphere_geom):  # a geometry's spheres are consecutive: reduce per run
                local = self._c_h[:, :3]
                covered, begin = np.unique(self.sphere_geom, return_index=True)
                centre = 0.5 * (np.minimum.reduceat(local, begin) + np.maximum.reduceat(local, begin))
                centres[covered, :3] = centre
                reach = np.linalg.norm(local - np.repeat(centre, np.diff(np.r_[begin, len(local)]), axis=0),
                                       axis=1) + self.sphere_radius
                radii[covered] = np.maximum.reduceat(reach, begin)
            slot = {j: i for i, j in enumerate(self._joints)}
            geom_slot = np.array([slot[int(j)] for j in self.geom_joint], dtype=int)
            first = np.array([a for a, _ in self.pairs], dtype=int)
            second = np.array([b for _, b in self.pairs], dtype=int)
            self._coarse = (centres, radii, geom_slot, first, second)
        centres, radii, geom_slot, first, second = self._coarse
        pairs = np.asarray(pairs, dtype=int)
        a, b = first.take(pairs), second.take(pairs)
        H = self._joint_placements(q)
        Ha, Hb = H.take(geom_slot.take(a), axis=0), H.take(geom_slot.take(b), axis=0)
        ca = np.einsum("sij,sj->si", Ha[:, :3, :], centres.take(a, axis=0))
        cb = np.einsum("sij,sj->si", Hb[:, :3, :], centres.take(b, axis=0))
        return np.linalg.norm(ca - cb, axis=1) - radii.take(a) - radii.take(b)

    def _subset_layout(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per pair, its first entry and entry count in :meth:`lower_bounds`' concatenated entries
        (sphere-sphere, then sphere-solid); per sphere-solid entry, its solid and its sphere."""
        if getattr(self, "_subset", None) is None:
            begin = np.zeros(self.n_pairs, dtype=int)
            count = np.zeros(self.n_pairs, dtype=int)
            if len(self._starts):
                ends = np.r_[self._starts[1:], len(self.ss_a) + len(self._solid_r)]
                begin[self._start_pair] = self._starts
                count[self._start_pair] = ends - self._starts
            solids = sorted(set(self.sb_g.tolist()) | set(self.sc_g.tolist()))
            index = {g: i for i, g in enumerate(solids)}
            solid_entry = np.array([index[g] for g in self.sb_g.tolist() + self.sc_g.tolist()],
                                   dtype=int)
            solid_sphere = np.r_[self.sb_s, self.sc_s].astype(int)
            self._subset = (begin, count, solid_entry, solid_sphere)
        return self._subset

    # ---------------------------------------------------------------- motion

    def _axis_radius(self, g: int, j: int) -> float:
        """Largest distance from joint ``j``'s rotation axis to geometry ``g`` (on joint ``j``); the
        origin radius when the joint is not a revolute joint about a known axis."""
        axes = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
                "JointModelRZ": (0.0, 0.0, 1.0), "JointModelRUBX": (1.0, 0.0, 0.0),
                "JointModelRUBY": (0.0, 1.0, 0.0), "JointModelRUBZ": (0.0, 0.0, 1.0)}
        axis = axes.get(self.model.joints[j].shortname())
        spheres = self._spheres_of[g]
        if axis is None or not len(spheres):
            return float(self.geom_radius[g])
        e = np.array(axis)
        c = self._c_h[spheres, :3]  # centres in the joint frame
        perp = c - np.outer(c @ e, e)
        return float(np.max(np.linalg.norm(perp, axis=1) + self.sphere_radius[spheres]))

    def _object_radii(self) -> dict[str, float]:
        """Per graspable object, its bounding radius about any of its handles.

        An object an object's gripper (a magnet on object ``p``) can hold moves with the robot
        gripper that carries ``p``: its origin is then at most ``d(p) + |gripper| + |handle|``
        from that gripper, ``d(p)`` being ``p``'s own such distance (one pass per object covers
        every chain, chains being acyclic)."""
        world = self.world
        norm = {name: float(np.linalg.norm(self.model.frames[info.frame_id].placement.translation))
                for name, info in list(world.handles.items()) + list(world.grippers.items())}
        origin: dict[str, float] = {}
        for handle in world.handles.values():
            origin[handle.object] = max(origin.get(handle.object, 0.0), norm[handle.name])
        magnets = [g for g in world.grippers.values() if g.object is not None]
        for _ in range(len(magnets) and len(world.objects)):
            for gripper in magnets:
                for handle in world.handles.values():
                    if handle.object != gripper.object:
                        via = origin.get(gripper.object, 0.0) + norm[gripper.name] + norm[handle.name]
                        origin[handle.object] = max(origin[handle.object], via)
        radii: dict[str, float] = {}
        for name, distance in origin.items():
            reach = max((self.geom_radius[g] for g in world.objects[name].geometries), default=0.0)
            radii[name] = distance + reach
        return radii

    def _body(self, g: int, grasped: dict[str, str], object_joint: dict[int, str],
              object_radius: dict[str, float]) -> tuple[int, float, float] | None:
        """(joint geometry ``g`` moves with, radius about its origin, radius about its axis), or
        None when it does not move (an obstacle, an object not grasped)."""
        j = int(self.geom_joint[g])
        if j in object_joint:
            name = object_joint[j]
            if name not in grasped:
                return None
            frame = self.model.frames[self.world.grippers[grasped[name]].frame_id]
            radius = float(np.linalg.norm(frame.placement.translation)) + object_radius.get(
                name, self.geom_radius[g])
            return frame.parentJoint, radius, radius
        if j == 0:
            return None
        return j, float(self.geom_radius[g]), self._axis_radius(g, j)

    def _column(self, body, object_joint: dict[int, str]) -> dict[int, float]:
        """{joint i: reach from i to the body} over the robot ancestors of the body's joint."""
        if body is None:
            return {}
        model = self.model
        j, radius, axis_radius = body
        out = {}
        length = 0.0
        own = True
        while j != 0:
            if j not in object_joint:
                # a revolute joint moves its own body's points by |dq| times their distance to its
                # axis
                out[j] = axis_radius if own else length + radius
            own = False
            length += float(np.linalg.norm(model.jointPlacements[j].translation))
            j = model.parents[j]
        return out

    def _is_revolute(self, j: int) -> bool:
        shortname = self.model.joints[j].shortname()
        return "Revolute" in shortname or shortname.startswith("JointModelR")

    def motion_matrix(self, grasped: dict[str, str] | None, active_pairs: np.ndarray) -> np.ndarray:
        """(nv, n_pairs): bound of the relative displacement of each pair's bodies per unit
        |dq_i|: for a joint that moves one body of the pair and not the other, its reach to that
        body (at least 1 for a prismatic joint); 0 for a joint moving both or neither."""
        world, model = self.world, self.model
        object_joint = {info.joint_id: name for name, info in world.objects.items()}
        grasped = grasped or {}
        object_radius = self._object_radii()
        M = np.zeros((model.nv, self.n_pairs))
        active = np.flatnonzero(active_pairs)
        ends = np.array(self.pairs, dtype=int).reshape(-1, 2).take(active, axis=0)
        columns = {int(g): self._column(self._body(int(g), grasped, object_joint, object_radius),
                                        object_joint) for g in np.unique(ends)}
        joints = sorted({j for column in columns.values() for j in column})
        if not joints:
            return M
        slot = {j: i for i, j in enumerate(joints)}
        reach = np.zeros((len(self.geom_joint), len(joints)))  # geometry x joint
        moves = np.zeros(reach.shape, dtype=bool)
        for g, column in columns.items():
            for j, value in column.items():
                reach[g, slot[j]], moves[g, slot[j]] = value, True
        a, b = ends[:, 0], ends[:, 1]
        only_a = moves.take(a, axis=0) & ~moves.take(b, axis=0)
        only_b = moves.take(b, axis=0) & ~moves.take(a, axis=0)
        entry = np.where(only_a, reach.take(a, axis=0), 0.0) + np.where(only_b, reach.take(b, axis=0), 0.0)
        for j, i in slot.items():
            value = entry[:, i] if self._is_revolute(j) else \
                np.where(only_a[:, i] | only_b[:, i], np.maximum(entry[:, i], 1.0), 0.0)
            start, count = model.idx_vs[j], model.nvs[j]
            M[start:start + count, active] = value
        M[~world.active_v] = 0.0
        return M

def _sphere_pairs(pairs: np.ndarray, first: np.ndarray, count: np.ndarray):
    """(pair, sphere a, sphere b) of every sphere-sphere entry of ``pairs`` (rows: pair, geometry
    a, geometry b), each pair's in the order ``for sa in a's spheres: for sb in b's spheres``."""
    k, a, b = pairs.T
    nb = count.take(b)
    n = count.take(a) * nb
    local = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
    nb_of = np.repeat(nb, n)
    return (np.repeat(k, n), np.repeat(first.take(a), n) + local // np.maximum(nb_of, 1),
            np.repeat(first.take(b), n) + local % np.maximum(nb_of, 1))


def _solid_entries(pairs: np.ndarray, first: np.ndarray, count: np.ndarray):
    """(pair, solid, sphere) of every sphere-solid entry of ``pairs`` (rows: pair, solid, the other
    geometry), each pair's in the order of the other geometry's spheres."""
    k, solid, other = pairs.T
    n = count.take(other)
    local = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
    return np.repeat(k, n), np.repeat(solid, n), np.repeat(first.take(other), n) + local
