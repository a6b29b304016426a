"""Collision checking of configurations and discretized paths, with a guaranteed resolution.

Resolution is measured with :class:`MotionMetric`, an upper bound on how far any
point of any moving body (a grasped object included) travels between two
configurations: ``D(q, q') = sum_i w_i |difference(q, q')_i|`` over the robots'
active velocity coordinates, where ``w_i`` is the largest distance from joint
``i``'s origin to a point of the bodies it carries (the chain of link offsets plus
the bounding radius of each geometry, plus the largest object a gripper of the
robot may hold). ``planner.validation_step`` (metres) is the largest ``D``
between two checked configurations of a path: with the default 0.01, no body
point moves more than 1 cm between two collision checks.

Pairs whose relative pose is constant along a leaf (an obstacle and an object in
placement, a grasped object and the bodies of its gripper's link) are checked once
at the path's start configuration instead of at every step (:meth:`PathValidator.use_leaf`).
"""

from __future__ import annotations

import re
import weakref

import numpy as np
import pinocchio as pin

from taskc.world import World


def _geometry_radius(geometry_object) -> tuple[float, float]:
    """(distance of the AABB centre from the geometry frame origin, AABB bounding radius)."""
    geometry = geometry_object.geometry
    geometry.computeLocalAABB()
    box = geometry.aabb_local
    centre = 0.5 * (np.array(box.min_) + np.array(box.max_))
    radius = 0.5 * float(np.linalg.norm(np.array(box.max_) - np.array(box.min_)))
    return float(np.linalg.norm(centre)), radius


class MotionMetric:
    """Upper bound of the displacement of any body point between two configurations (metres)."""

    def __init__(self, world: World):
        self.world = world
        model, cm = world.model, world.collision_model
        nv = model.nv
        object_joints = {info.joint_id for info in world.objects.values()}
        # reach[j]: max distance from joint j's origin to a point of a geometry carried by j (through
        # its descendants), computed from the constant link offsets (configuration independent).
        reach = np.zeros(model.njoints)
        geometry_reach = {}
        for g in cm.geometryObjects:
            offset, radius = _geometry_radius(g)
            geometry_reach.setdefault(g.parentJoint, 0.0)
            geometry_reach[g.parentJoint] = max(
                geometry_reach[g.parentJoint], float(np.linalg.norm(g.placement.translation)) + offset + radius)
        # largest object a gripper may hold: its bounding radius about any of its handles
        object_radius = 0.0
        for handle in world.handles.values():
            info = world.objects[handle.object]
            handle_offset = float(np.linalg.norm(model.frames[handle.frame_id].placement.translation))
            for gi in info.geometries:
                offset, radius = _geometry_radius(cm.geometryObjects[gi])
                object_radius = max(object_radius, handle_offset + offset + radius)
        gripper_reach = {}
        for gripper in world.grippers.values():
            frame = model.frames[gripper.frame_id]
            joint = frame.parentJoint
            gripper_reach[joint] = max(gripper_reach.get(joint, 0.0),
                                       float(np.linalg.norm(frame.placement.translation)) + object_radius)
        for j in range(model.njoints - 1, 0, -1):
            if j in object_joints:
                continue
            own = max(geometry_reach.get(j, 0.0), gripper_reach.get(j, 0.0))
            children = [c for c in range(j + 1, model.njoints) if model.parents[c] == j and c not in object_joints]
            through = max([float(np.linalg.norm(model.jointPlacements[c].translation)) + reach[c] for c in children],
                          default=0.0)
            reach[j] = max(own, through)
        weights = np.zeros(nv)
        for j in range(1, model.njoints):
            if j in object_joints:
                continue
            start, count = model.idx_vs[j], model.nvs[j]
            shortname = model.joints[j].shortname()
            prismatic = "Prismatic" in shortname or re.fullmatch(r"JointModelP[XYZ]", shortname) is not None
            weights[start:start + count] = 1.0 if prismatic else max(reach[j], 1e-3)
        weights[~world.active_v] = 0.0
        self.weights = weights
        self.reach = reach

    def distance(self, qa: np.ndarray, qb: np.ndarray) -> float:
        return float(self.weights @ np.abs(pin.difference(self.world.model, qa, qb)))

    def rate(self, direction_v: np.ndarray) -> float:
        """Displacement bound per unit of a velocity-space direction."""
        return float(self.weights @ np.abs(direction_v))


class PathValidator:
    """Collision checks for the planner: counts checks and time, knows which pairs a leaf makes constant."""

    def __init__(self, world: World, step: float):
        self.world = world
        self.step = float(step)
        self.metric = MotionMetric(world)
        self.model = world.model
        self.cm = world.collision_model
        self.data = world.model.createData()
        self.gdata = pin.GeometryData(self.cm)
        self.checks = 0
        self._active_key = None
        cm = self.cm
        object_joints = {info.joint_id: name for name, info in world.objects.items()}
        self._pair_joints = []
        for pair in cm.collisionPairs:
            ja, jb = cm.geometryObjects[pair.first].parentJoint, cm.geometryObjects[pair.second].parentJoint
            self._pair_joints.append((ja, jb))
        self._object_joints = object_joints
        # rigid body of each joint: its nearest ancestor whose coordinates move (locked joints are rigid)
        model = world.model
        locked_joints = set()
        for index in world.locked_q:
            for j in range(1, model.njoints):
                if model.idx_qs[j] == index and model.nqs[j] == 1:
                    locked_joints.add(j)
        self._rigid_root = {0: 0}
        for j in range(1, model.njoints):
            self._rigid_root[j] = self._rigid_root[model.parents[j]] if j in locked_joints else j
        self._active = np.ones(len(self._pair_joints), dtype=bool)
        self._bounds = None  # SphereBounds, built on first continuous use (the plan checker never needs it)
        self._motion = {}
        self.pair_evaluations = 0
        self._end_cache: dict = {}
        # pairs of two primitive convex shapes: coal's exact distance costs about a collision test there
        # (~2 us) and is up to twice coal's collision ``distance_lower_bound``
        primitive = [type(g.geometry).__name__ in _PRIMITIVES for g in cm.geometryObjects]
        self._exact = [primitive[p.first] and primitive[p.second] for p in cm.collisionPairs]
        self._exact_array = np.array(self._exact, dtype=bool)
        self.last_collision_pairs: list[tuple[str, str]] = []

    # ---------------------------------------------------------------- pair activation

    def use_leaf(self, grasped: dict[str, str] | None) -> None:
        """Activate only the pairs whose relative pose can change on a leaf.

        ``grasped`` maps object name -> gripper name for the objects held on the leaf;
        other objects do not move. ``None`` activates every pair (a plain check).
        """
        key = None if grasped is None else tuple(sorted(grasped.items()))
        if key == self._active_key:
            return
        self._active_key = key
        if grasped is None:
            for k in range(len(self._pair_joints)):
                self.gdata.activateCollisionPair(k)
            self._active[:] = True
            return
        body_of = {}
        for joint, name in self._object_joints.items():
            if name in grasped:
                gripper = self.world.grippers[grasped[name]]
                body_of[joint] = self._rigid_root[self.model.frames[gripper.frame_id].parentJoint]
            else:
                body_of[joint] = 0
        for k, (ja, jb) in enumerate(self._pair_joints):
            ba = body_of.get(ja, self._rigid_root[ja])
            bb = body_of.get(jb, self._rigid_root[jb])
            if ba == bb:
                self.gdata.deactivateCollisionPair(k)
            else:
                self.gdata.activateCollisionPair(k)
            self._active[k] = ba != bb

    # ---------------------------------------------------------------- checks

    def is_free(self, q: np.ndarray) -> bool:
        self.checks += 1
        pin.updateGeometryPlacements(self.model, self.data, self.cm, self.gdata, q)
        return not pin.computeCollisions(self.cm, self.gdata, True)

    def colliding_pairs(self, q: np.ndarray) -> list[tuple[str, str]]:
        pin.updateGeometryPlacements(self.model, self.data, self.cm, self.gdata, q)
        pin.computeCollisions(self.cm, self.gdata, False)
        names = self.cm.geometryObjects
        return [(names[p.first].name, names[p.second].name)
                for k, (p, r) in enumerate(zip(self.cm.collisionPairs, self.gdata.collisionResults))
                if self.gdata.activeCollisionPairs[k] and r.isCollision()]

    def first_collision(self, qs: list[np.ndarray], skip_first: bool = True) -> int | None:
        """Index of a colliding configuration of ``qs`` (coarse-to-fine order), or None.

        The order visits the sequence by bisection (middle first), so that a path that
        collides is usually rejected after a few checks; a path that is free costs
        one check per configuration either way. Returns the *smallest* colliding index
        found among those checked once one collision is known, so that the valid
        prefix ``qs[:index]`` is free.
        """
        n = len(qs)
        start = 1 if skip_first else 0
        if n <= start:
            return None
        free = set()
        for index in _bisection_order(start, n):
            if not self.is_free(qs[index]):
                # a collision: find the first one before it (sequentially, the prefix is wanted)
                for earlier in range(start, index):
                    if earlier not in free and not self.is_free(qs[earlier]):
                        return earlier
                return index
            free.add(index)
        return None


    # ---------------------------------------------------------------- continuous validation (planner)

    def _sphere_bounds(self):
        if self._bounds is None:
            from taskc.plan.bounds import SphereBounds

            entry = _WORLD_CACHE.get(id(self.world))
            if entry is None or entry[0]() is not self.world:
                entry = (weakref.ref(self.world), {})
                _WORLD_CACHE[id(self.world)] = entry
                weakref.finalize(self.world, _WORLD_CACHE.pop, id(self.world), None)
            cache = entry[1]
            if "bounds" not in cache:
                cache["bounds"] = SphereBounds(self.world)
                cache["motion"] = {}
            self._bounds = cache["bounds"]
            self._motion = cache["motion"]  # per leaf key: shared by every planner on this world
        return self._bounds

    def _motion_matrix(self) -> np.ndarray:
        bounds = self._sphere_bounds()
        key = self._active_key
        if key not in self._motion:
            grasped = None if key is None else dict(key)
            self._motion[key] = bounds.motion_matrix(grasped, self._active)
        return self._motion[key]

    def prepare(self, leaf_keys) -> None:
        """Build the sphere model and the motion bounds of the given leaves now (setup, not search)."""
        for grasped in leaf_keys:
            self.use_leaf(grasped)
            self._motion_matrix()
        self.use_leaf(None)

    def _lower_bounds(self, q: np.ndarray, idx: np.ndarray, need=None) -> np.ndarray | None:
        """Distance lower bounds of the pairs ``idx`` at ``q`` (aligned with ``idx``; None: one collides).

        Spheres first (all pairs, vectorized) when many pairs are asked, then coal
        (``computeCollision``: exact collision test + its ``distance_lower_bound``) for
        the pairs whose sphere bound is <= 0 or below ``need``.
        """
        self.checks += 1
        if len(idx) > _SPHERES_FROM:
            lb = self._sphere_bounds().lower_bounds(q).take(idx)
            # coal where the spheres prove nothing, and for primitive pairs whose exact distance may cover
            # what the spheres do not (elsewhere coal's collision bound is rarely better than the spheres')
            weak = lb <= 0.0 if need is None else (lb <= 0.0) | ((lb < need) & self._exact_array.take(idx))
            refine = np.flatnonzero(weak)
        else:
            lb = np.full(len(idx), -np.inf)
            refine = range(len(idx))
        if len(refine):
            cm, gdata = self.cm, self.gdata
            pin.updateGeometryPlacements(self.model, self.data, cm, gdata, q)
            results = gdata.collisionResults
            self.pair_evaluations += len(refine)
            pairs = idx.tolist()
            for i in (refine.tolist() if isinstance(refine, np.ndarray) else refine):
                bound = self._pair_bound(pairs[i], results)
                if bound is None:
                    return None
                lb[i] = max(lb[i], bound)
        return lb

    def _end_bounds(self, q: np.ndarray, idx: np.ndarray) -> np.ndarray | None:
        """:meth:`_lower_bounds` of every active pair at a node or target (the last few are cached)."""
        key = (q.tobytes(), self._active_key)
        cache = self._end_cache
        if key in cache:
            return cache[key]
        lb = self._lower_bounds(q, idx)
        if len(cache) >= 64:
            cache.pop(next(iter(cache)))
        cache[key] = lb
        return lb

    def is_free_fast(self, q: np.ndarray) -> bool:
        """Same answer as :meth:`is_free` on the active pairs (spheres prove most pairs free, coal the rest)."""
        return self._end_bounds(q, np.flatnonzero(self._active)) is not None

    def path_collision(self, qs: list[np.ndarray], follow=None) -> bool:
        """True when the polyline ``qs`` (objects moved by ``follow`` between points) collides.

        Continuous (HPP's Dichotomy with distance lower bounds): for a pair with lower
        bounds ``d_a``, ``d_b`` at the ends of a piece of the path along which its bodies
        move relative to each other by at most ``L`` (:meth:`SphereBounds.motion_matrix`),
        the piece is free for that pair when ``d_a + d_b >= L``; otherwise the piece is
        split at its middle (a point of ``qs`` while the piece spans several). Splitting a
        pair stops when its bodies move relative to each other by at most ``step`` along the
        piece (both ends free): the discretized resolution of ``planner.validation_step``,
        reached only by pairs closer than that (nearly touching links), every other pair
        is certified continuously. Pieces are visited breadth first, so a colliding path is
        usually rejected after few evaluations. ``last_collision_pairs`` names the
        colliding pair.
        """
        n = len(qs) - 1
        active = np.flatnonzero(self._active)
        if n < 1:
            return self._end_bounds(qs[0], active) is None
        model = self.model
        M = self._motion_matrix()
        if n == 1:
            dq = np.abs(pin.difference(model, qs[0], qs[1]))[None, :]
        else:
            dq = np.abs(np.array([pin.difference(model, qs[k], qs[k + 1]) for k in range(n)]))
        B = dq @ M.take(active, axis=1)  # (n, active pairs): relative displacement bounds per segment
        L = np.vstack([np.zeros((1, B.shape[1])), np.cumsum(B, axis=0)])
        step = self.step
        l0 = self._end_bounds(qs[0], active)
        if l0 is None:
            return True
        ln = self._end_bounds(qs[n], active)
        if ln is None:
            return True
        sel = np.flatnonzero(l0 + ln < L[n])  # positions (into ``active``) still to certify
        small = _SPHERES_FROM
        act = active.tolist()
        Lt = Bt = None  # per pair lists over the points, for the scalar (few pairs) branch
        if len(sel) <= small:
            Lt, Bt = L.T.tolist(), B.T.tolist()
            queue = [(0.0, float(n), sel.tolist(), l0.take(sel).tolist(), ln.take(sel).tolist())] if len(sel) else []
        else:
            queue = [(0.0, float(n), sel, l0.take(sel), ln.take(sel))]
        head = 0
        while head < len(queue):
            ta, tb, sel, la, lb = queue[head]
            head += 1
            if tb - ta < 1e-9:
                names = self.cm.geometryObjects
                pair = self.cm.collisionPairs[int(act[sel[0]])]
                self.last_collision_pairs = [(names[pair.first].name, names[pair.second].name)]
                return True  # touching: no positive bound
            integer = tb - ta >= 2 and ta == int(ta) and tb == int(tb)
            if integer:
                tm = float((int(ta) + int(tb)) // 2)
                q = qs[int(tm)]
            else:
                tm = 0.5 * (ta + tb)
                k = min(int(tm), n - 1)
                q = pin.interpolate(model, qs[k], qs[k + 1], tm - k)
                if follow is not None:
                    q = follow(q)
            ka, kb, km = min(int(ta), n - 1), min(int(tb), n - 1), min(int(tm), n - 1)
            fa, fb, fm = ta - ka, tb - kb, tm - km
            if isinstance(sel, list):  # a handful of pairs: plain floats beat numpy's per-call overhead
                lm = self._bounds_few(q, [act[p] for p in sel])
                if lm is None:
                    return True
                left, right = ([], [], [], []), ([], [], [], [])
                for i, p in enumerate(sel):
                    Lp, Bp = Lt[p], Bt[p]
                    Aa, Am, Ab = Lp[ka] + fa * Bp[ka], Lp[km] + fm * Bp[km], Lp[kb] + fb * Bp[kb]
                    # a pair stays to split while its bounds do not cover the piece and its bodies move
                    # relative to each other by more than the resolution ``step`` along it (ends free)
                    if la[i] + lm[i] < Am - Aa and Am - Aa > step:
                        left[0].append(p)
                        left[1].append(la[i])
                        left[2].append(lm[i])
                    if lm[i] + lb[i] < Ab - Am and Ab - Am > step:
                        right[0].append(p)
                        right[1].append(lm[i])
                        right[2].append(lb[i])
                if left[0]:
                    queue.append((ta, tm, left[0], left[1], left[2]))
                if right[0]:
                    queue.append((tm, tb, right[0], right[1], right[2]))
                continue
            Aa = L[ka].take(sel) + fa * B[ka].take(sel)
            Am = L[km].take(sel) + fm * B[km].take(sel)
            Ab = L[kb].take(sel) + fb * B[kb].take(sel)
            left_len, right_len = Am - Aa, Ab - Am
            need = np.maximum(left_len - la, right_len - lb)
            lm = self._lower_bounds(q, active.take(sel), need)
            if lm is None:
                return True
            for a, b, keep in ((ta, tm, (la + lm < left_len) & (left_len > step)),
                               (tm, tb, (lm + lb < right_len) & (right_len > step))):
                child = np.flatnonzero(keep)
                if not len(child):
                    continue
                lo, hi = (la, lm) if a == ta else (lm, lb)
                if len(child) <= small:
                    if Lt is None:
                        Lt, Bt = L.T.tolist(), B.T.tolist()
                    queue.append((a, b, sel.take(child).tolist(), lo.take(child).tolist(), hi.take(child).tolist()))
                else:
                    queue.append((a, b, sel.take(child), lo.take(child), hi.take(child)))
        return False

    def _bounds_few(self, q: np.ndarray, pairs: list[int]) -> list[float] | None:
        """coal's ``distance_lower_bound`` of a few pairs at ``q`` (None: one collides)."""
        self.checks += 1
        cm, gdata = self.cm, self.gdata
        pin.updateGeometryPlacements(self.model, self.data, cm, gdata, q)
        results = gdata.collisionResults
        self.pair_evaluations += len(pairs)
        out = []
        for k in pairs:
            bound = self._pair_bound(k, results)
            if bound is None:
                return None
            out.append(bound)
        return out

    def _pair_bound(self, k: int, results) -> float | None:
        """Lower bound of pair ``k``'s distance at the current placements, None if it collides."""
        cm, gdata = self.cm, self.gdata
        if self._exact[k]:
            pin.computeDistance(cm, gdata, k)
            distance = gdata.distanceResults[k].min_distance
            if distance > _EXACT_MARGIN:
                return distance - _EXACT_MARGIN
        if pin.computeCollision(cm, gdata, k):
            pair = cm.collisionPairs[k]
            names = cm.geometryObjects
            self.last_collision_pairs = [(names[pair.first].name, names[pair.second].name)]
            return None
        return results[k].distance_lower_bound


#: Sphere model and motion bounds per world (they depend on the model only).
_WORLD_CACHE: dict = {}  # id(world) -> (weakref to it, {"bounds", "motion"})

#: Geometry types whose pairs get coal's exact distance as their bound (GJK on two primitives).
_PRIMITIVES = ("Box", "Cylinder", "Sphere", "Capsule", "Cone", "Ellipsoid")

#: Below this exact distance (m) the collision test decides (GJK's tolerance is ~1e-6).
_EXACT_MARGIN = 1e-5

#: Above this many pairs to bound at one configuration, the vectorized sphere bounds go first.
_SPHERES_FROM = 30


def _bisection_order(start: int, stop: int):
    """Indices start..stop-1: the last one, then midpoints of ever finer intervals."""
    yield stop - 1
    intervals = [(start - 1, stop - 1)]
    while intervals:
        next_intervals = []
        for low, high in intervals:
            if high - low < 2:
                continue
            middle = (low + high) // 2
            yield middle
            next_intervals.append((low, middle))
            next_intervals.append((middle, high))
        intervals = next_intervals
