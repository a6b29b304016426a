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
from taskc.graph.tolerances import satisfied
from taskc.plan.context import PlanningContext
from taskc.plan.validation import grasp_key
from taskc.world import World


def grasped_objects(world: World, state) -> dict[str, str]:
    """``{object: robot gripper}`` of the grasps of a graph state (the first gripper listed wins for
    an object).

    An object held by an object's gripper (a magnet) moves with whatever carries that object:
    it maps to the robot gripper holding the carrier (through a chain of such grasps), and is
    left out, like the carrier, when the carrier rests in placement.
    """
    direct: dict[str, str] = {}
    grasps = getattr(state, "grasps", None) or ()
    if isinstance(grasps, dict):
        grasps = list(grasps.items())
    for grasp in grasps:
        if isinstance(grasp, (tuple, list)):
            gripper, handle = grasp[0], grasp[1]
        else:
            gripper, handle = grasp.gripper, grasp.handle
        obj = world.handles[handle].object
        direct.setdefault(obj, gripper)
    out: dict[str, str] = {}
    for obj, gripper in direct.items():
        seen = {obj}
        while gripper is not None and world.grippers[gripper].object is not None:
            carrier = world.grippers[gripper].object
            gripper = None if carrier in seen else direct.get(carrier)
            seen.add(carrier)
        if gripper is not None:
            out[obj] = gripper
    return dict(sorted(out.items()))


#: Projected paths (lift, put, closed chains) keep a point every this many validation steps.
PROJECTED_SPACING = 4.0

@dataclass
class PathResult:
    ok: bool
    qs: list[np.ndarray] = field(default_factory=list)  # on the leaf, qs[0] = qa
    s: list[float] = field(default_factory=list)  # straight-line parameter of each point, in [0, 1]
    reason: str = ""  # "projection" or "discontinuity" when not ok
    projections: int = 0


class Leaf:
    """One leaf of one transition (see the module docstring)."""

    def __init__(self, context: PlanningContext, transition, q0: np.ndarray,
                 grasped: dict[str, str], threshold: float = 1e-4, max_iterations: int = 40,
                 constraints=None):
        world = context.world
        self.world = world
        self.transition = transition
        self.q0 = np.array(q0, dtype=float)
        self.grasped = grasped
        self.model = world.model
        self.data = context.data  # the run's scratch: no state is kept in it between calls
        if constraints is None:
            constraints = transition.constraints_with_rhs(transition.leaf_of(self.q0))
        self.items = list(constraints)
        self.threshold = float(threshold)
        #: a tighter bound on the rows Newton solves (None: the threshold alone); the rows follow()
        #: keeps constant keep the error they have at q0, which may be up to the threshold
        self.newton_tolerance = None
        # object poses relative to their gripper (grasped) or the world (not grasped), at q0
        self._relative = {}
        self._fixed = {}
        if grasped:
            pin.framesForwardKinematics(self.model, self.data, self.q0)
        for name, info in world.objects.items():
            if name in grasped:
                pose = pin.XYZQUATToSE3(self.q0[info.q_slice])
                frame = world.grippers[grasped[name]].frame_id
                self._relative[name] = (frame, self.data.oMf[frame].actInv(pose), info.q_slice)
            else:
                self._fixed[name] = (info.q_slice, self.q0[info.q_slice].copy())
        key = grasp_key(grasped)
        self._newton_items = [(c, rhs) for c, rhs in self.items
                              if not context.preserved(c, key, lambda c=c: self._preserved(c))]
        self.needs_projection = bool(self._newton_items)
        # The constraints follow() keeps constant still count in the residual the checker measures
        # (their error at q0): Newton stops when the whole stack is below the threshold.
        self._constant_sq = self._constant_error_sq(key, context) if self.needs_projection else 0.0
        self._attached = [(frame, relative, qs, world.objects[name].v_slice)
                          for name, (frame, relative, qs) in self._relative.items()]
        self._attached_action = [(frame, relative.inverse().toActionMatrix(), v_slice)
                                 for frame, relative, _, v_slice in self._attached]
        self._robot_v_index = context.robot_v_index
        self._limited_q_index = context.limited_q_index
        self._lower, self._upper = context.lower, context.upper
        self.max_iterations = max_iterations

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
        if hasattr(constraint, "frame_a") and hasattr(constraint, "frame_b"):
            a, b = self._frame_owner(constraint.frame_a), self._frame_owner(constraint.frame_b)
            for first, second in ((a, b), (b, a)):
                if first[0] == "gripper" and second[0] == "object" \
                        and self.grasped.get(second[1]) == first[1]:
                    return True
            return all(o[0] == "env" or (o[0] == "object" and o[1] not in self.grasped)
                       for o in (a, b))
        placement = getattr(constraint, "placement", constraint)
        if hasattr(placement, "object") and hasattr(placement, "pairs"):
            if placement.object in self.grasped:
                return False
            return not any(p.support_moves for p in placement.pairs)
        return False

    def _constant_error_sq(self, key, context) -> float:
        """Squared norm, at ``q0``, of the errors of the constraints Newton leaves out."""
        constant = [(c, rhs) for c, rhs in self.items
                    if context.preserved(c, key, lambda c=c: self._preserved(c))]
        if not constant:
            return 0.0
        update_kinematics(self.model, self.data, self.q0)
        errors = [c.difference(c.compute(self.data)[0], rhs) for c, rhs in constant]
        return float(sum(e @ e for e in errors))

    def _holds(self, newton_norm: float) -> bool:
        """The whole leaf's residual (Newton's part and the constant part) passes the threshold, and
        Newton's part its own tolerance when one is set (targets: :attr:`newton_tolerance`)."""
        if self.newton_tolerance is not None and not newton_norm < self.newton_tolerance:
            return False
        return satisfied(math.sqrt(newton_norm * newton_norm + self._constant_sq), self.threshold)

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

    def drifts(self, q: np.ndarray) -> dict[str, float]:
        """Per object, how far it is at ``q`` from where the leaf keeps it: ``|log6(T0^-1 T)|`` with
        ``T`` its pose in its gripper (grasped) or in the world (not grasped), ``T0`` the same at q0."""
        out = {}
        if self._relative:
            pin.framesForwardKinematics(self.model, self.data, q)
        for name, (frame, relative, qs) in self._relative.items():
            current = self.data.oMf[frame].actInv(pin.XYZQUATToSE3(q[qs]))
            out[name] = float(np.linalg.norm(pin.log6(relative.actInv(current)).vector))
        for name, (qs, value) in self._fixed.items():
            moved = pin.XYZQUATToSE3(value).actInv(pin.XYZQUATToSE3(q[qs]))
            out[name] = float(np.linalg.norm(pin.log6(moved).vector))
        return out

    def holds(self, q: np.ndarray) -> bool:
        """``q`` is on this leaf under the checker's test: residual and every object's drift below
        the threshold (a configuration not made by :meth:`follow`, e.g. a node joined to a tree)."""
        return satisfied(self.residual(q), self.threshold) and \
            all(satisfied(d, self.threshold) for d in self.drifts(q).values())

    def residual(self, q: np.ndarray) -> float:
        if not self.items:
            return 0.0
        update_kinematics(self.model, self.data, q)
        total = 0.0
        for c, rhs in self.items:
            e = c.difference(c.compute(self.data)[0], rhs)
            total += float(e @ e)
        return math.sqrt(total)

    def project(self, q: np.ndarray, max_iterations: int | None = None):
        """Newton projection of ``q`` on the leaf, moving the robots only; returns (q, success).

        Objects are explicit functions of the robots (:meth:`follow`): the unknowns are
        the robots' active joints, and a grasped object's motion enters the Jacobian
        through its gripper's (``J_eff = J_robot + J_object · Ad(rel^-1) · J_gripper``),
        so that leaf parameters stay exactly constant. Damped least squares
        (damping 1e-3), step halving when the error grows, joint limits clamped.
        """
        q = self.follow(np.array(q, dtype=float))
        items = self._newton_items
        if not items:
            return q, True
        model, _data = self.model, self.data
        iterations = self.max_iterations if max_iterations is None else max_iterations
        norm, e, J = self._stack(q)
        for _ in range(iterations):
            if self._holds(norm):
                return q, True
            Jr = J.take(self._robot_v_index, axis=1)
            A = Jr @ Jr.T
            A.flat[::A.shape[0] + 1] += 1e-3
            dv_r = -Jr.T @ np.linalg.solve(A, e)
            step = 1.0
            for _ in range(5):
                dv = np.zeros(model.nv)
                dv[self._robot_v_index] = step * dv_r
                candidate = pin.integrate(model, q, dv)
                limited = self._limited_q_index
                candidate[limited] = np.clip(candidate[limited], self._lower, self._upper)
                candidate = self.follow(candidate)
                new_norm, new_e, new_J = self._stack(candidate)
                if new_norm < norm:
                    break
                step *= 0.5
            else:
                # no descent along the Newton direction: stuck (a local minimum, a limit)
                return q, False
            q, norm, e, J = candidate, new_norm, new_e, new_J
        return q, self._holds(norm)

    def _stack(self, q):
        """(error norm, stacked error, effective Jacobian) of the constraints Newton must solve,
        at ``q``."""
        data = self.data
        update_kinematics(self.model, data, q)
        items = self._newton_items
        if len(items) == 1:
            c, rhs = items[0]
            value, J = c.compute(data)
            e = c.difference(value, rhs)
        else:
            errors, jacobians = [], []
            for c, rhs in items:
                value, jac = c.compute(data)
                errors.append(c.difference(value, rhs))
                jacobians.append(jac)
            e = np.concatenate(errors)
            J = np.vstack(jacobians)
        if self._attached:
            for frame, action, v_slice in self._attached_action:
                Jg = pin.getFrameJacobian(self.model, data, frame, pin.ReferenceFrame.LOCAL)
                J = J + J[:, v_slice] @ action @ Jg
                J[:, v_slice] = 0.0
        return float(np.sqrt(e @ e)), e, J

    def point(self, qa: np.ndarray, qb: np.ndarray, s: float, offset: np.ndarray | None = None
              ) -> tuple[np.ndarray, bool]:
        """The path's configuration at parameter ``s``: interpolated, objects following,
        projected if needed.

        ``offset`` (a velocity-space correction, e.g. the previous point's projection minus its
        interpolation) warm-starts the projection.
        """
        q = pin.interpolate(self.model, qa, qb, s)
        if not self.needs_projection:
            return self.follow(q), True
        if offset is not None:
            q = pin.integrate(self.model, q, offset)
        return self.project(q)


def interpolate(leaf: Leaf, qa: np.ndarray, qb: np.ndarray, step: float, metric,
                max_refine: int = 5) -> PathResult:
    """Configurations of the projected straight path ``qa -> qb`` on ``leaf``, at most ``step``
    apart.

    A leaf that needs no projection gives just ``[qa, qb]``: the path is the straight
    line (objects following), validated continuously and timed from its two ends.
    Projected points are ``PROJECTED_SPACING * step`` apart (the collision validation of
    the polyline is continuous; the spacing only serves the continuity test and timing).
    """
    if not leaf.needs_projection:
        ends = [np.array(qa, dtype=float), np.array(qb, dtype=float)]
        return PathResult(True, ends, [0.0, 1.0], "", 0)
    step = step * PROJECTED_SPACING
    distance = metric.distance(qa, qb)
    n = max(1, math.ceil(distance / step))
    qs = [np.array(qa, dtype=float)]
    ss = [0.0]
    projections = 0
    model = leaf.model
    offset = None  # the last projected point's correction: a first-order warm start for the next
    for k in range(1, n + 1):
        target_s = k / n
        pending = [target_s]
        while pending:
            s = pending[-1]
            if s == 1.0:
                q = np.array(qb, dtype=float)
            else:
                q, ok = leaf.point(qa, qb, s, offset)
                if ok:
                    offset = pin.difference(model, pin.interpolate(model, qa, qb, s), q)
                    offset[~leaf.world.active_v] = 0.0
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
