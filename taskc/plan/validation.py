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
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from taskc.world import World

if TYPE_CHECKING:
    from taskc.plan.context import PlanningContext


#: The grasps of a leaf as a hashable key: sorted ``(object, gripper)`` pairs; None: every pair active.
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


class PathValidator:
    """Collision checks for the planner: counts checks and time, knows which pairs a leaf makes constant.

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
                for k, (p, r) in enumerate(zip(self.cm.collisionPairs, self.gdata.collisionResults))
                if self.gdata.activeCollisionPairs[k] and r.isCollision()]

    # ---------------------------------------------------------------- continuous validation (planner)

    def _motion_matrix(self) -> np.ndarray:
        """Motion bounds of the active leaf's pairs (:meth:`PlanningContext.motion_matrix`)."""
        return self.context.motion_matrix(self._active_key, self._active)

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
            lb = self.context.sphere_bounds.lower_bounds(q).take(idx)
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


#: Geometry types whose pairs get coal's exact distance as their bound (GJK on two primitives).
_PRIMITIVES = ("Box", "Cylinder", "Sphere", "Capsule", "Cone", "Ellipsoid")

#: Below this exact distance (m) the collision test decides (GJK's tolerance is ~1e-6).
_EXACT_MARGIN = 1e-5

#: Above this many pairs to bound at one configuration, the vectorized sphere bounds go first.
_SPHERES_FROM = 30

