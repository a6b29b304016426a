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
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin

from taskc.world import World

if TYPE_CHECKING:
    from taskc.plan.context import PlanningContext


#: The grasps of a leaf as a hashable key: sorted ``(object, gripper)`` pairs; None: every pair
#: active.
GraspKey = tuple[tuple[str, str], ...] | None


def grasp_key(grasped: dict[str, str] | None) -> GraspKey:
    """The hashable key of a leaf's grasps ``{object: gripper}`` (None stays None)."""
    return None if grasped is None else tuple(sorted(grasped.items()))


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
        # reach[j]: max distance from joint j's origin to a point of a geometry carried by j
        # (through its descendants), from the constant link offsets (configuration independent).
        reach = np.zeros(model.njoints)
        geometry_reach = {}
        for g in cm.geometryObjects:
            offset, radius = _geometry_radius(g)
            geometry_reach.setdefault(g.parentJoint, 0.0)
            origin = float(np.linalg.norm(g.placement.translation))
            geometry_reach[g.parentJoint] = max(geometry_reach[g.parentJoint],
                                                origin + offset + radius)
        # largest object a gripper may hold: its bounding radius about any of its handles
        object_radius = 0.0
        for handle in world.handles.values():
            info = world.objects[handle.object]
            handle_frame = model.frames[handle.frame_id]
            handle_offset = float(np.linalg.norm(handle_frame.placement.translation))
            for gi in info.geometries:
                offset, radius = _geometry_radius(cm.geometryObjects[gi])
                object_radius = max(object_radius, handle_offset + offset + radius)
        gripper_reach = {}
        for gripper in world.grippers.values():
            frame = model.frames[gripper.frame_id]
            joint = frame.parentJoint
            frame_offset = float(np.linalg.norm(frame.placement.translation))
            gripper_reach[joint] = max(gripper_reach.get(joint, 0.0), frame_offset + object_radius)
        for j in range(model.njoints - 1, 0, -1):
            if j in object_joints:
                continue
            own = max(geometry_reach.get(j, 0.0), gripper_reach.get(j, 0.0))
            children = [c for c in range(j + 1, model.njoints)
                        if model.parents[c] == j and c not in object_joints]
            through = max([float(np.linalg.norm(model.jointPlacements[c].translation)) + reach[c]
                           for c in children], default=0.0)
            reach[j] = max(own, through)
        weights = np.zeros(nv)
        for j in range(1, model.njoints):
            if j in object_joints:
                continue
            start, count = model.idx_vs[j], model.nvs[j]
            shortname = model.joints[j].shortname()
            prismatic = "Prismatic" in shortname \
                or re.fullmatch(r"JointModelP[XYZ]", shortname) is not None
            weights[start:start + count] = 1.0 if prismatic else max(reach[j], 1e-3)
        weights[~world.active_v] = 0.0
        self.weights = weights

    def distance(self, qa: np.ndarray, qb: np.ndarray) -> float:
        return float(self.weights @ np.abs(pin.difference(self.world.model, qa, qb)))


class PathValidator:
    """Collision checks for the planner: counts checks and time, knows which pairs a leaf makes
    constant.

    Its geometry data is its own (which pairs are active is part of it); the metric, the
    sphere model and the motion bounds come from the run's ``context``.
    """

    def __init__(self, context: PlanningContext, step: float):
        world = context.world
        self.context = context
        self.world = world
        self.step = float(step)
        self.metric = context.metric
        self.model = world.model
        self.cm = world.collision_model
        scratch = world.new_data()
        self.data = scratch.data
        self.gdata = scratch.collision_data
        self.checks = 0
        self._active_key = None
        cm = self.cm
        object_joints = {info.joint_id: name for name, info in world.objects.items()}
        geometries = cm.geometryObjects
        self._pair_joints = [(geometries[p.first].parentJoint, geometries[p.second].parentJoint)
                             for p in cm.collisionPairs]
        self._object_joints = object_joints
        # rigid body of each joint: its nearest ancestor whose coordinates move (locked joints are
        # rigid)
        model = world.model
        locked_joints = set()
        for index in world.locked_q:
            for j in range(1, model.njoints):
                if model.idx_qs[j] == index and model.nqs[j] == 1:
                    locked_joints.add(j)
        locked_joints |= {base.joint_id for base in world.planar_bases.values() if base.locked}
        self._rigid_root = {0: 0}
        for j in range(1, model.njoints):
            self._rigid_root[j] = self._rigid_root[model.parents[j]] if j in locked_joints else j
        self._active = np.ones(len(self._pair_joints), dtype=bool)
        self.pair_evaluations = 0
        self._end_cache: dict = {}
        # pairs of two primitive convex shapes: coal's exact distance costs about a collision test
        # there (~2 us) and is up to twice coal's collision ``distance_lower_bound``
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
        key = grasp_key(grasped)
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
                for k, (p, r) in enumerate(zip(self.cm.collisionPairs, self.gdata.collisionResults,
                                               strict=True))
                if self.gdata.activeCollisionPairs[k] and r.isCollision()]

    # ---------------------------------------------------------------- bounds (checker)

    def active_pairs(self) -> np.ndarray:
        """Indices of the pairs the current leaf (:meth:`use_leaf`) can change."""
        return np.flatnonzero(self._active)

    def pair_lower_bounds(self, q: np.ndarray, pairs: np.ndarray) -> np.ndarray | None:
        """Distance lower bounds of ``pairs`` at ``q`` whatever their activation (spheres, then coal
        where they prove nothing); None when one collides (named in :attr:`last_collision_pairs`)."""
        return self._lower_bounds(q, pairs)

    def relative_motion(self, qa: np.ndarray, qb: np.ndarray, pairs: np.ndarray) -> np.ndarray:
        """Bound of how far the bodies of each of ``pairs`` move relative to each other along the
        straight interpolation ``qa -> qb`` on the current leaf (objects following it)."""
        dq = np.abs(pin.difference(self.model, qa, qb))
        return dq @ self._motion_matrix().take(pairs, axis=1)

    def pairs_collide(self, q: np.ndarray, pairs: list[int]) -> bool:
        """coal on ``pairs`` only at ``q``."""
        return self._bounds_few(q, pairs) is None

    def leaf_motion_matrix(self) -> np.ndarray:
        """(nv, pairs) motion bounds of the current leaf (:meth:`use_leaf`); zero columns for the
        pairs it keeps rigid."""
        return self._motion_matrix()

    def coal_bounds(self, q: np.ndarray, pairs: list[int], exact=frozenset()) -> list[float | None]:
        """coal's lower bound of each of ``pairs`` at ``q`` (the bound :meth:`path_collision` uses),
        None for each pair that collides; every pair is evaluated, whatever its activation.

        Pairs in ``exact`` whose collision bound is below :attr:`step` get coal's exact distance
        (less a GJK margin) instead: tighter on meshes, whose collision bound can be millimetres
        where the distance is centimetres, and 10-500 times dearer.
        """
        self.checks += 1
        cm, gdata = self.cm, self.gdata
        pin.updateGeometryPlacements(self.model, self.data, cm, gdata, q)
        results = gdata.collisionResults
        self.pair_evaluations += len(pairs)
        out = []
        for k in pairs:
            bound = self._pair_bound(k, results)
            if bound is not None and bound < self.step and k in exact and not self._exact[k]:
                pin.computeDistance(cm, gdata, k)
                bound = max(bound, gdata.distanceResults[k].min_distance - _EXACT_MARGIN)
            out.append(bound)
        return out

    # ---------------------------------------------------------------- continuous (planner)

    def _motion_matrix(self) -> np.ndarray:
        """Motion bounds of the active leaf's pairs (:meth:`PlanningContext.motion_matrix`)."""
        return self.context.motion_matrix(self._active_key, self._active)

    def prepare(self, leaf_keys) -> None:
        """Build the sphere model and the motion bounds of the given leaves now (setup, not
        search)."""
        for grasped in leaf_keys:
            self.use_leaf(grasped)
            self._motion_matrix()
        self.use_leaf(None)

    def _lower_bounds(self, q: np.ndarray, idx: np.ndarray, need=None) -> np.ndarray | None:
        """Distance lower bounds of the pairs ``idx`` at ``q`` (aligned with ``idx``; None: one
        collides).

        Spheres first (all pairs, vectorized) when many pairs are asked, then coal
        (``computeCollision``: exact collision test + its ``distance_lower_bound``) for
        the pairs whose sphere bound is <= 0 or below ``need``.
        """
        self.checks += 1
        if len(idx) > _SPHERES_FROM:
            lb = self.context.sphere_bounds.lower_bounds(q).take(idx)
            # coal where the spheres prove nothing, and for primitive pairs whose exact distance
            # may cover what the spheres do not (elsewhere coal's collision bound is rarely better
            # than the spheres')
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
        """:meth:`_lower_bounds` of every active pair at a node or target (the last few are
        cached)."""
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
        """Same answer as :meth:`is_free` on the active pairs (spheres prove most pairs free,
        coal the rest)."""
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
        active = np.flatnonzero(self._active)
        if len(qs) < 2:
            return self._end_bounds(qs[0], active) is None
        motion = _PolylineMotion(self.model, qs, follow, self._motion_matrix().take(active, axis=1))
        bound_start = self._end_bounds(qs[0], active)
        if bound_start is None:
            return True
        bound_end = self._end_bounds(qs[-1], active)
        if bound_end is None:
            return True
        uncertified = np.flatnonzero(bound_start + bound_end < motion.total)
        if not len(uncertified):
            return False
        queue = [_Piece.of(0.0, float(motion.n), uncertified, bound_start, bound_end)]
        active_list = active.tolist()
        head = 0
        while head < len(queue):  # breadth first
            piece = queue[head]
            head += 1
            if piece.tb - piece.ta < 1e-9:
                self._name_collision(active_list[piece.pairs[0]])
                return True  # touching: no positive bound
            tm, q = motion.middle(piece.ta, piece.tb)
            if isinstance(piece.pairs, list):
                children = self._split_few_pairs(motion, piece, tm, q, active_list)
            else:
                children = self._split_many_pairs(motion, piece, tm, q, active)
            if children is None:
                return True
            queue.extend(children)
        return False

    def _split_few_pairs(self, motion: _PolylineMotion, piece: _Piece, tm: float, q: np.ndarray,
                         active: list[int]) -> list[_Piece] | None:
        """The halves of ``piece`` split at ``tm`` (configuration ``q``) that still need splitting,
        for a handful of pairs (plain floats beat numpy's per-call overhead); None: ``q`` collides.

        A pair stays to split on a half while its bounds do not cover the half and its bodies
        move relative to each other by more than the resolution ``step`` along it.
        """
        bound_m = self._bounds_few(q, [active[p] for p in piece.pairs])
        if bound_m is None:
            return None
        cumulative, segment = motion.per_pair()
        last = motion.n - 1  # :meth:`_PolylineMotion.locate` inline (the planner's hottest loop)
        ka, km, kb = min(int(piece.ta), last), min(int(tm), last), min(int(piece.tb), last)
        fa, fm, fb = piece.ta - ka, tm - km, piece.tb - kb
        left, right = ([], [], []), ([], [], [])
        step, bound_a, bound_b = self.step, piece.bound_a, piece.bound_b
        for i, p in enumerate(piece.pairs):
            cumulative_p, segment_p = cumulative[p], segment[p]
            travel_a = cumulative_p[ka] + fa * segment_p[ka]
            travel_m = cumulative_p[km] + fm * segment_p[km]
            travel_b = cumulative_p[kb] + fb * segment_p[kb]
            if bound_a[i] + bound_m[i] < travel_m - travel_a and travel_m - travel_a > step:
                left[0].append(p)
                left[1].append(bound_a[i])
                left[2].append(bound_m[i])
            if bound_m[i] + bound_b[i] < travel_b - travel_m and travel_b - travel_m > step:
                right[0].append(p)
                right[1].append(bound_m[i])
                right[2].append(bound_b[i])
        children = []
        if left[0]:
            children.append(_Piece(piece.ta, tm, *left))
        if right[0]:
            children.append(_Piece(tm, piece.tb, *right))
        return children

    def _split_many_pairs(self, motion: _PolylineMotion, piece: _Piece, tm: float, q: np.ndarray,
                          active: np.ndarray) -> list[_Piece] | None:
        """:meth:`_split_few_pairs` for many pairs, vectorized (spheres first, coal where they
        prove too little to certify a half)."""
        pairs = piece.pairs
        travel_a, travel_m, travel_b = (motion.travel(t, pairs) for t in (piece.ta, tm, piece.tb))
        left_length, right_length = travel_m - travel_a, travel_b - travel_m
        need = np.maximum(left_length - piece.bound_a, right_length - piece.bound_b)
        bound_m = self._lower_bounds(q, active.take(pairs), need)
        if bound_m is None:
            return None
        step = self.step
        children = []
        halves = ((piece.ta, tm, piece.bound_a, bound_m, left_length),
                  (tm, piece.tb, bound_m, piece.bound_b, right_length))
        for ta, tb, bound_a, bound_b, length in halves:
            keep = np.flatnonzero((bound_a + bound_b < length) & (length > step))
            if len(keep):
                children.append(_Piece.of(ta, tb, pairs.take(keep), bound_a.take(keep),
                                          bound_b.take(keep), selected=True))
        return children

    def _name_collision(self, k: int) -> None:
        """Record pair ``k`` as the colliding pair (:attr:`last_collision_pairs`)."""
        pair = self.cm.collisionPairs[k]
        names = self.cm.geometryObjects
        self.last_collision_pairs = [(names[pair.first].name, names[pair.second].name)]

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
            self._name_collision(k)
            return None
        return results[k].distance_lower_bound


class _Piece(NamedTuple):
    """A piece ``[ta, tb]`` of a polyline's parameter still to certify for some pairs.

    ``pairs`` are positions into the validator's active pairs, ``bound_a`` / ``bound_b`` their
    distance lower bounds at the piece's ends: plain lists for a handful of pairs, arrays for
    more (:meth:`PathValidator._split_few_pairs` / :meth:`~PathValidator._split_many_pairs`).
    """

    ta: float
    tb: float
    pairs: list[int] | np.ndarray
    bound_a: list[float] | np.ndarray
    bound_b: list[float] | np.ndarray

    @staticmethod
    def of(ta: float, tb: float, pairs: np.ndarray, bound_a: np.ndarray, bound_b: np.ndarray,
           selected: bool = False) -> _Piece:
        """The piece for ``pairs`` (their bounds ``bound_a[pairs]``, or ``bound_a`` itself when
        ``selected``), as lists when they are few."""
        if not selected:
            bound_a, bound_b = bound_a.take(pairs), bound_b.take(pairs)
        if len(pairs) <= _SPHERES_FROM:
            return _Piece(ta, tb, pairs.tolist(), bound_a.tolist(), bound_b.tolist())
        return _Piece(ta, tb, pairs, bound_a, bound_b)


class _PolylineMotion:
    """How far the bodies of each active pair may move relative to each other along a polyline.

    The polyline ``qs`` is parameterized by ``t`` in ``[0, n]``: ``qs[k]`` at ``t = k``, the
    straight interpolation (objects put back on the leaf by ``follow``) in between. With ``M``
    the (nv, active pairs) motion bound matrix, ``segment[k] = |difference(qs[k], qs[k+1])| @ M``
    bounds the relative displacement of each pair's bodies along segment ``k`` and
    ``cumulative[k]`` (the sum of the segments before ``k``) along ``qs[0] .. qs[k]``; the
    displacement from ``qs[0]`` to parameter ``t`` is bounded by :meth:`travel`, linear inside a
    segment, so that the relative motion along ``[ta, tb]`` is at most
    ``travel(tb) - travel(ta)``.
    """

    def __init__(self, model, qs: list[np.ndarray], follow, motion_matrix: np.ndarray):
        self.model, self.qs, self.follow = model, qs, follow
        self.n = n = len(qs) - 1
        if n == 1:
            dq = np.abs(pin.difference(model, qs[0], qs[1]))[None, :]
        else:
            dq = np.abs(np.array([pin.difference(model, qs[k], qs[k + 1]) for k in range(n)]))
        self.segment = dq @ motion_matrix  # (n, pairs)
        start = np.zeros((1, self.segment.shape[1]))
        self.cumulative = np.vstack([start, np.cumsum(self.segment, axis=0)])
        self.total = self.cumulative[n]
        self._per_pair = None

    def locate(self, t: float) -> tuple[int, float]:
        """(segment index, parameter inside it) of the polyline parameter ``t``."""
        k = min(int(t), self.n - 1)
        return k, t - k

    def travel(self, t: float, pairs: np.ndarray) -> np.ndarray:
        """Bound of the relative displacement of ``pairs`` from ``qs[0]`` to parameter ``t``."""
        k, f = self.locate(t)
        return self.cumulative[k].take(pairs) + f * self.segment[k].take(pairs)

    def per_pair(self) -> tuple[_Columns, _Columns]:
        """``cumulative`` and ``segment`` as per-pair lists of floats, each pair's built when first
        asked (a dense polyline of hundreds of points has hundreds of pairs, few of them split)."""
        if self._per_pair is None:
            self._per_pair = (_Columns(self.cumulative), _Columns(self.segment))
        return self._per_pair

    def middle(self, ta: float, tb: float) -> tuple[float, np.ndarray]:
        """The parameter splitting ``[ta, tb]`` and its configuration: the middle point of ``qs``
        while the piece spans several, the interpolated (and followed) middle otherwise."""
        if tb - ta >= 2 and ta == int(ta) and tb == int(tb):
            tm = float((int(ta) + int(tb)) // 2)
            return tm, self.qs[int(tm)]
        tm = 0.5 * (ta + tb)
        k, f = self.locate(tm)
        q = pin.interpolate(self.model, self.qs[k], self.qs[k + 1], f)
        if self.follow is not None:
            q = self.follow(q)
        return tm, q


class _Columns(dict):
    """``columns[p]``: column ``p`` of ``matrix`` as a list of floats, converted on first use."""

    def __init__(self, matrix: np.ndarray):
        super().__init__()
        self.matrix = matrix

    def __missing__(self, p: int) -> list[float]:
        column = self[p] = self.matrix[:, p].tolist()
        return column


#: Geometry types whose pairs get coal's exact distance as their bound (GJK on two primitives).
_PRIMITIVES = ("Box", "Cylinder", "Sphere", "Capsule", "Cone", "Ellipsoid")

#: Below this exact distance (m) the collision test decides (GJK's tolerance is ~1e-6).
_EXACT_MARGIN = 1e-5

#: Above this many pairs to bound at one configuration, the vectorized sphere bounds go first.
_SPHERES_FROM = 30

