"""Paths on a leaf: straight interpolation, progressive projection, continuity check.

A *leaf* is the set of configurations a transition's path may visit when it starts
at ``q0``: the transition's path constraints, its leaf constraints with the
right-hand side of ``q0`` and, implied by them, objects that are not grasped stay
where they are at ``q0`` and grasped objects keep their pose in their gripper.

:meth:`Leaf.follow` applies that last rule exactly (it rewrites the objects'
coordinates from the robots'), so that on most transitions (free motion with
objects in placement, transport of a held object) the straight interpolation of
the robots' joints already satisfies every constraint and no projection is
needed. Only transitions whose constraints also bind the robot (lift and put with
a vertical guide, two grippers on one object) are projected point by point
(Newton, warm-started from the interpolated point).

:func:`interpolate` returns the configurations of the path at most
``step`` apart (:class:`~taskc.plan.validation.MotionMetric`), each on the leaf
(residual below the threshold); the path is refused as *discontinuous* when two
successive projected points stay farther apart than the step after the
interval is bisected ``max_refine`` times (the projection jumped to another branch).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from taskc.graph.constraints import update_kinematics
from taskc.world import World


def grasped_objects(world: World, state) -> dict[str, str]:
    """``{object: gripper}`` of the grasps of a graph state (first gripper listed wins for an object)."""
    out: dict[str, str] = {}
    grasps = getattr(state, "grasps", None) or ()
    if isinstance(grasps, dict):
        grasps = list(grasps.items())
    for grasp in grasps:
        if isinstance(grasp, (tuple, list)):
            gripper, handle = grasp[0], grasp[1]
        else:
            gripper, handle = grasp.gripper, grasp.handle
        obj = world.handles[handle].object
        out.setdefault(obj, gripper)
    return dict(sorted(out.items()))


@dataclass
class PathResult:
    ok: bool
    qs: list[np.ndarray] = field(default_factory=list)  # on the leaf, qs[0] = qa
    s: list[float] = field(default_factory=list)  # straight-line parameter of each point, in [0, 1]
    reason: str = ""  # "projection" or "discontinuity" when not ok
    projections: int = 0


class Leaf:
    """One leaf of one transition (see the module docstring)."""

    def __init__(self, world: World, transition, q0: np.ndarray, projector, grasped: dict[str, str]):
        self.world = world
        self.transition = transition
        self.q0 = np.array(q0, dtype=float)
        self.projector = projector
        self.grasped = grasped
        self.model = world.model
        self.data = world.model.createData()
        items = {}
        for c in getattr(transition, "path_constraints", None) or ():
            items[c.name] = (c, None)
        leaf = list(getattr(transition, "leaf_constraints", None) or ())
        if leaf:
            rhs = transition.leaf_of(self.q0)
            if isinstance(rhs, dict):
                rhs = [rhs[c.name] for c in leaf]
            for c, r in zip(leaf, rhs):
                items[c.name] = (c, np.asarray(r, dtype=float))
        self.items = list(items.values())
        self.threshold = projector.threshold
        # object poses relative to their gripper (grasped) or the world (not grasped), at q0
        pin.framesForwardKinematics(self.model, self.data, self.q0)
        self._relative = {}
        self._fixed = {}
        for name, info in world.objects.items():
            pose = pin.XYZQUATToSE3(self.q0[info.q_slice])
            if name in grasped:
                frame = world.grippers[grasped[name]].frame_id
                self._relative[name] = (frame, self.data.oMf[frame].actInv(pose), info.q_slice)
            else:
                self._fixed[name] = (info.q_slice, self.q0[info.q_slice].copy())
        self.needs_projection = any(not self._preserved(c) for c, _ in self.items)

    # ---------------------------------------------------------------- structure

    def _frame_owner(self, frame_id: int):
        """("object", name) / ("gripper", name) / ("robot", None) / ("env", None) for a frame."""
        joint = self.model.frames[frame_id].parentJoint
        for name, info in self.world.objects.items():
            if info.joint_id == joint:
                return "object", name
        for name, gripper in self.world.grippers.items():
            if gripper.frame_id == frame_id:
                return "gripper", name
        return ("env", None) if joint == 0 else ("robot", None)

    def _preserved(self, constraint) -> bool:
        """True when :meth:`follow` keeps the constraint's value constant along any robot motion."""
        kind = getattr(constraint, "kind", "")
        if kind in ("locked-joint", "locked_joint"):
            return True
        if hasattr(constraint, "frame_a") and hasattr(constraint, "frame_b"):
            a, b = self._frame_owner(constraint.frame_a), self._frame_owner(constraint.frame_b)
            for first, second in ((a, b), (b, a)):
                if first[0] == "gripper" and second[0] == "object" and self.grasped.get(second[1]) == first[1]:
                    return True
            return all(o[0] in ("env",) or (o[0] == "object" and o[1] not in self.grasped) for o in (a, b))
        placement = getattr(constraint, "placement", constraint)
        if hasattr(placement, "object") and hasattr(placement, "pairs"):
            if placement.object in self.grasped:
                return False
            return not any(p.support_moves for p in placement.pairs)
        return False

    # ---------------------------------------------------------------- evaluation

    def follow(self, q: np.ndarray) -> np.ndarray:
        """``q`` with every object put where the leaf says (in place, or in its gripper)."""
        if self._relative:
            pin.framesForwardKinematics(self.model, self.data, q)
            for (frame, relative, qs) in self._relative.values():
                q[qs] = pin.SE3ToXYZQUAT(self.data.oMf[frame] * relative)
        for (qs, value) in self._fixed.values():
            q[qs] = value
        return q

    def residual(self, q: np.ndarray) -> float:
        if not self.items:
            return 0.0
        update_kinematics(self.model, self.data, q)
        total = 0.0
        for c, rhs in self.items:
            e = c.difference(c.compute(self.data)[0], rhs)
            total += float(e @ e)
        return math.sqrt(total)

    def project(self, q: np.ndarray):
        """Newton projection of ``q`` on the leaf; returns (q, success)."""
        result = self.projector.project(q, self.items)
        return result.q, result.success

    def point(self, qa: np.ndarray, qb: np.ndarray, s: float) -> tuple[np.ndarray, bool]:
        """The path's configuration at parameter ``s``: interpolated, objects following, projected if needed."""
        q = self.follow(pin.interpolate(self.model, qa, qb, s))
        if not self.needs_projection or self.residual(q) < self.threshold:
            return q, True
        q, ok = self.project(q)
        return q, ok


def interpolate(leaf: Leaf, qa: np.ndarray, qb: np.ndarray, step: float, metric, max_refine: int = 5) -> PathResult:
    """Configurations of the projected straight path ``qa -> qb`` on ``leaf``, at most ``step`` apart."""
    distance = metric.distance(qa, qb)
    n = max(1, math.ceil(distance / step))
    qs = [np.array(qa, dtype=float)]
    ss = [0.0]
    projections = 0
    for k in range(1, n + 1):
        target_s = k / n
        pending = [target_s]
        while pending:
            s = pending[-1]
            if s == 1.0:
                q = np.array(qb, dtype=float)
            else:
                q, ok = leaf.point(qa, qb, s)
                projections += 1 if leaf.needs_projection else 0
                if not ok:
                    return PathResult(False, qs, ss, "projection", projections)
            gap = metric.distance(qs[-1], q)
            if gap <= step * (1.0 + 1e-9):
                qs.append(q)
                ss.append(s)
                pending.pop()
                continue
            if (s - ss[-1]) * n < 2.0 ** -max_refine:
                return PathResult(False, qs, ss, "discontinuity", projections)
            pending.append(0.5 * (ss[-1] + s))
    return PathResult(True, qs, ss, "", projections)
