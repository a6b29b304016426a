"""Quasi-static balance of a legged (floating-base) robot: the constraints every state carries.

The paper's level-1 system task for its humanoid is quasi-static equilibrium, "also used
during motion planning": a robot standing on flat ground (the plane ``z = 0``) stays in
equilibrium, moving slowly, while its feet do not move and the horizontal projection of
its centre of mass lies inside the support polygon (the convex hull of its soles).

``balance: fixed`` (the default; walking is out of scope) gives, for each floating-base
robot with feet, two kinds of constraints, added to every state and so to every
transition's path:

* ``<robot>/<foot> on the ground`` (:func:`foot_constraint`): the pose of the sole frame in
  the world equals its pose at the initial configuration, projected on the ground
  (height 0, no tilt, the initial x, y and yaw). This is HPP's static-stability foot
  constraint, a relative pose foot/ground whose right-hand side is set once from the
  initial configuration (``setConstantRightHandSide``): a
  :class:`~taskc.graph.constraints.RelativePose` of the sole frame in the universe
  frame (whose Jacobian is zero) with that pose as target.
* ``<robot>/com in support`` (:class:`ComInSupport`): one row, the excess of the
  robot's centre of mass ``c`` (its subtree's, objects excluded) over the support polygon
  shrunk by :data:`SUPPORT_MARGIN`: ``excess(c_x, c_y)`` of
  :class:`~taskc.graph.tolerances.PolygonEdges`, 0 inside, the distance to the nearest
  shrunk edge line outside, an inequality the Newton projector handles as it does a
  placement's polygon row. Its Jacobian is ``n_k^T J_com[:2]`` (``n_k`` the outward
  normal of the violated edge, ``J_com`` the world-frame CoM Jacobian), 0 inside.

``balance: sliding`` is HPP's sliding stability (``createSlidingStabilityConstraint``): the
feet may slide together on the ground, the robot keeping its posture over them. With
``f_0`` the first foot of ``feet`` and every right-hand side set once from the initial
configuration, every state carries:

* ``<robot>/<f_0> on the ground`` (3 rows): height, roll and pitch of ``f_0``'s sole, a
  :class:`~taskc.graph.constraints.RelativePose` in the universe masked to ``(z, rx, ry)``:
  ``[p(X)_z, log3(R(X))_x, log3(R(X))_y] = 0`` with ``X = ground^{-1} T_world_f0``; its zero
  set is exactly "``f_0`` flat on ``z = 0``" (``log3`` has no x, y part iff ``R(X)`` turns
  about z). Its x, y and yaw are free: the feet slide.
* ``<robot>/<f_k> relative to <f_0>`` (6 rows, each other foot): the pose of ``f_k`` in
  ``f_0`` equals its initial one (both put on the ground), a full
  :class:`~taskc.graph.constraints.RelativePose`.
* ``<robot>/com relative to <f_0>`` (:class:`ComRelativeToFoot`, 3 rows): the robot's CoM in
  ``f_0``'s frame equals its initial value, ``R^T (c - p) - c_0`` (``R, p`` the pose of
  ``f_0``), Jacobian ``R^T (J_c - J_p + [c - p]_x J_w)`` (``J_p``, ``J_w`` the
  LOCAL_WORLD_ALIGNED frame Jacobian's linear and angular rows: ``d(R^T) = -R^T [w]_x``).

The CoM then stays where it was over the moving support polygon: no inequality is needed;
``taskc check`` measures it over the polygon of the feet where they are
(:func:`balance_violations`).

A legged robot whose soles do not touch the ground at the initial configuration is
refused (:func:`check_initial_stance`): it would have to step, which taskc does not plan;
so is a whole-body goal configuration whose feet are not where the balance mode lets them
be (:func:`check_goal_stance`).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from taskc.errors import GraphError
from taskc.graph.constraints import Constraint, RelativePose
from taskc.graph.tolerances import PolygonEdges, exceeds
from taskc.world.feet import convex_hull

LOCAL_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: Metres: the CoM stays this far inside every edge of the support polygon.
SUPPORT_MARGIN = 0.03

#: Metres / radians: how far from the ground (height, tilt) a sole may be at the initial
#: configuration (spec poses are written to the mm; the planner projects it onto the ground).
STANCE_TOLERANCE = 2e-3

#: Metres / radians: how far a foot of a whole-body goal configuration may be from where the balance
#: mode keeps it (the planner projects the goal; beyond this the robot would have to step).
STEP_TOLERANCE = 1e-2

#: The masks of :class:`~taskc.graph.constraints.RelativePose` rows (tx, ty, tz, rx, ry, rz).
ON_THE_GROUND = (False, False, True, True, True, False)  # height, roll, pitch; x, y, yaw slide


def ground_pose(pose: pin.SE3) -> pin.SE3:
    """``pose`` put on the ground: same x, y and yaw, height 0, no roll or pitch."""
    R = pose.rotation
    yaw = math.atan2(R[1, 0], R[0, 0])
    return pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, yaw), np.array([pose.translation[0], pose.translation[1], 0.0]))


def foot_constraint(world, foot, q_init: np.ndarray) -> RelativePose:
    """``<foot> on the ground``: the sole frame at its initial pose put on the ground (module docstring)."""
    target = ground_pose(world.frame_pose(q_init, foot.frame_id))
    return RelativePose(f"{foot.name} on the ground", world.model, 0, foot.frame_id, target=target, kind="foot")


def support_polygon(world, feet, q_init: np.ndarray) -> np.ndarray:
    """Convex hull (N x 2, counter-clockwise, world x-y) of the soles at their ground poses."""
    corners = []
    for foot in feet:
        pose = ground_pose(world.frame_pose(q_init, foot.frame_id))
        for x, y in foot.polygon:
            corners.append(pose.act(np.array([x, y, 0.0]))[:2])
    return convex_hull(np.array(corners))


def robot_com(model: pin.Model, data: pin.Data, root_joint: int) -> np.ndarray:
    """The CoM in the world of the subtree of ``root_joint`` (the robot without the objects), from the joint
    placements in ``data`` (Pinocchio leaves a subtree's centre of mass ``data.com[j]`` in the frame of its root
    joint ``j``)."""
    pin.centerOfMass(model, data, pin.KinematicLevel.POSITION, True)
    return data.oMi[root_joint].act(data.com[root_joint])


class ComRelativeToFoot(Constraint):
    """The robot's CoM in the sole frame of a foot equals ``target`` (3 rows, ``balance: sliding``).

    Value ``R^T (c - p) - target`` with ``(R, p)`` the world pose of the sole frame and ``c`` the CoM
    of the subtree of ``root_joint`` (:func:`robot_com`); Jacobian ``R^T (J_c - J_p + [c - p]_x J_w)``
    (module docstring).
    """

    kind = "balance"

    def __init__(self, name: str, model: pin.Model, root_joint: int, frame: int, target: np.ndarray):
        super().__init__(name, model, 3)
        self.root_joint = int(root_joint)
        self.frame = int(frame)
        self.target = np.array(target, dtype=float)
        #: the robot is the whole model (no objects): Pinocchio's whole-model CoM Jacobian, 10x cheaper
        self.whole_model = all(self._descends(j) for j in range(1, model.njoints))

    def _descends(self, joint: int) -> bool:
        while joint not in (0, self.root_joint):
            joint = self.model.parents[joint]
        return joint == self.root_joint

    def _com_and_jacobian(self, data: pin.Data) -> tuple[np.ndarray, np.ndarray]:
        """The CoM (world) and its (3, nv) Jacobian, from the placements and joint Jacobians in ``data``."""
        if self.whole_model:
            J_c = pin.jacobianCenterOfMass(self.model, data, False)
            return data.com[0].copy(), J_c
        return robot_com(self.model, data, self.root_joint), \
            pin.jacobianSubtreeCenterOfMass(self.model, data, self.root_joint)

    def in_foot(self, data: pin.Data) -> np.ndarray:
        """The CoM in the sole frame (``data`` updated by :func:`~taskc.graph.constraints.update_kinematics`)."""
        pose = data.oMf[self.frame]
        return pose.rotation.T @ (robot_com(self.model, data, self.root_joint) - pose.translation)

    def compute(self, data):
        pose = data.oMf[self.frame]
        com, J_c = self._com_and_jacobian(data)
        offset = com - pose.translation
        J_f = pin.getFrameJacobian(self.model, data, self.frame, LOCAL_WORLD_ALIGNED)
        R_t = pose.rotation.T
        return R_t @ offset - self.target, R_t @ (J_c - J_f[:3] + pin.skew(offset) @ J_f[3:])

    def to_json(self):
        out = super().to_json()
        out.update({"target": [float(x) for x in self.target]})
        return out


class ComInSupport(Constraint):
    """The robot's CoM over its support polygon shrunk by ``margin`` (1 row, see the module docstring).

    ``root_joint`` is the robot's free-flyer: the CoM is that of its subtree (the robot
    without the objects), computed by ``pin.jacobianSubtreeCenterOfMass`` from the joint
    placements :func:`~taskc.graph.constraints.update_kinematics` leaves in ``data``.
    """

    kind = "balance"

    def __init__(self, name: str, model: pin.Model, root_joint: int, polygon: np.ndarray,
                 margin: float = SUPPORT_MARGIN):
        super().__init__(name, model, 1)
        self.root_joint = int(root_joint)
        self.edges = PolygonEdges(polygon)
        self.polygon = self.edges.vertices
        self.margin = float(margin)

    def com(self, data: pin.Data) -> np.ndarray:
        """The robot's CoM in the world (:func:`robot_com`)."""
        return robot_com(self.model, data, self.root_joint)

    def com_jacobian(self, data: pin.Data) -> np.ndarray:
        """The (3, nv) world-frame Jacobian of :meth:`com`."""
        return pin.jacobianSubtreeCenterOfMass(self.model, data, self.root_joint)

    def compute(self, data):
        excess, normal = self.edges.excess(self.com(data)[:2], self.margin)
        if normal is None:  # inside: the row and its Jacobian are 0 (no CoM Jacobian needed)
            return np.zeros(1), np.zeros((1, self.model.nv))
        return np.array([excess]), (normal @ self.com_jacobian(data)[:2])[None, :]

    def outside(self, q: np.ndarray) -> float:
        """How far the CoM at ``q`` is outside the support polygon itself (no margin; <= 0 inside)."""
        c = self.com(self._updated(q))
        return float(np.max(self.edges.normals @ c[:2] - self.edges.offsets))

    def to_json(self):
        out = super().to_json()
        out.update({"polygon": [[float(x), float(y)] for x, y in self.polygon], "margin": self.margin})
        return out


def check_initial_stance(world, q_init: np.ndarray) -> None:
    """Refuse a legged robot whose soles are off the ground at ``q_init`` (:class:`GraphError`, spec line)."""
    for index, robot in enumerate(world.spec.robots):
        if robot.name not in world.bases:
            continue
        for f, link in enumerate(robot.feet):
            foot = world.feet[f"{robot.name}/{link}"]
            pose = world.frame_pose(q_init, foot.frame_id)
            height = float(pose.translation[2])
            tilt = float(np.linalg.norm(pin.log3(ground_pose(pose).rotation.T @ pose.rotation)))
            why = []
            if abs(height) > STANCE_TOLERANCE:
                why.append(f"its sole is {height:+.4f} m from the ground plane z = 0")
            if tilt > STANCE_TOLERANCE:
                why.append(f"its sole is tilted {tilt:.4f} rad from flat")
            if why:
                location = world.document.location(("robots", index, "feet", f))
                raise GraphError(
                    f"{location}: foot `{link}` of the legged robot `{robot.name}` does not touch the ground at the "
                    f"initial configuration: {'; '.join(why)} ({exceeds(max(abs(height), tilt), STANCE_TOLERANCE)}); "
                    "taskc plans with the feet fixed where they stand (stepping is out of scope): set "
                    "`base_pose` and the initial joint values so that every sole lies flat on z = 0")


def _pose_gap(a: pin.SE3, b: pin.SE3) -> tuple[float, float]:
    """(metres, radians) between two poses."""
    return float(np.linalg.norm(b.translation - a.translation)), float(np.linalg.norm(pin.log3(a.rotation.T
                                                                                              @ b.rotation)))


def _goal_foot_gaps(world, robot, q_init: np.ndarray, q_goal: np.ndarray, with_base: bool):
    """(foot link, metres, radians, where it should be) for each foot of ``robot`` at ``q_goal`` away from
    where its balance mode keeps it: each other foot relative to the first as at ``q_init``; with the goal's
    base pose given, the first foot where it stands (``fixed``) or flat on the ground (``sliding``)."""
    feet = feet_of(world, robot.name)
    grounds = [ground_pose(world.frame_pose(q_init, foot.frame_id)) for foot in feet]
    at_goal = [world.frame_pose(q_goal, foot.frame_id) for foot in feet]
    links = robot.feet
    gaps = []
    if with_base:
        target = grounds[0] if robot.balance == "fixed" else ground_pose(at_goal[0])
        gaps.append((links[0], *_pose_gap(target, at_goal[0]),
                     "where it stands at the initial configuration" if robot.balance == "fixed"
                     else "flat on the ground z = 0"))
    for k in range(1, len(feet)):
        expected, actual = grounds[0].actInv(grounds[k]), at_goal[0].actInv(at_goal[k])
        gaps.append((links[k], *_pose_gap(expected, actual), f"where it stands relative to `{links[0]}`"))
    return [gap for gap in gaps if max(gap[1], gap[2]) > STEP_TOLERANCE]


def check_goal_stance(world, q_init: np.ndarray, q_goal: np.ndarray) -> None:
    """Refuse a whole-body goal configuration (``goal.robots``, ``goal.base_poses``) of a legged robot whose
    feet are not where its balance mode keeps them: reaching it needs a step (:class:`GraphError`, spec line)."""
    goal = world.spec.task.goal
    for robot in world.spec.robots:
        if robot.name not in world.bases or robot.name not in goal.robots:
            continue
        with_base = robot.name in goal.base_poses
        gaps = _goal_foot_gaps(world, robot, q_init, q_goal, with_base)
        if not gaps:
            continue
        link, metres, radians, where = gaps[0]
        key = "base_poses" if link == robot.feet[0] else "robots"  # the base put it there, or the legs
        location = world.document.location(("task", "goal", key, robot.name))
        keeps = ("keeps the feet where they stand" if robot.balance == "fixed"
                 else "lets the feet slide together on the ground, keeping their relative pose")
        raise GraphError(
            f"{location}: at the goal configuration, foot `{link}` of the legged robot `{robot.name}` is "
            f"{metres:.4f} m / {radians:.4f} rad from {where} ({exceeds(max(metres, radians), STEP_TOLERANCE)}): "
            f"`balance: {robot.balance}` {keeps}, so this goal needs a step, and walking is out of scope: give "
            "a goal configuration whose feet are where the balance keeps them")


def feet_of(world, robot: str) -> list:
    """The :class:`~taskc.world.feet.FootInfo` of ``robot``'s feet, in the spec's order."""
    spec_robot = next(r for r in world.spec.robots if r.name == robot)
    return [world.feet[f"{robot}/{link}"] for link in spec_robot.feet]


def balance_mode(world, robot: str) -> str:
    """``fixed`` or ``sliding``: the spec's ``balance`` of ``robot``."""
    return next(r.balance for r in world.spec.robots if r.name == robot)


def sliding_constraints(world, robot: str, q_init: np.ndarray) -> list[Constraint]:
    """``balance: sliding``'s constraints of ``robot`` (module docstring), right-hand sides from ``q_init``."""
    base = world.bases[robot]
    first, *others = feet_of(world, robot)
    link = first.name.split("/", 1)[1]
    ground = ground_pose(world.frame_pose(q_init, first.frame_id))
    out: list[Constraint] = [RelativePose(f"{first.name} on the ground", world.model, 0, first.frame_id,
                                          target=ground, mask=ON_THE_GROUND, kind="foot")]
    for foot in others:
        target = ground.actInv(ground_pose(world.frame_pose(q_init, foot.frame_id)))
        out.append(RelativePose(f"{foot.name} relative to {link}", world.model, first.frame_id, foot.frame_id,
                                target=target, kind="foot"))
    data = world.forward(q_init)
    pin.computeJointJacobians(world.model, data, q_init)
    com = robot_com(world.model, data, base.joint_id)
    out.append(ComRelativeToFoot(f"{robot}/com relative to {link}", world.model, base.joint_id, first.frame_id,
                                 ground.actInv(com)))
    return out


def balance_constraints(world, q_init: np.ndarray) -> list[Constraint]:
    """The balance constraints of every floating-base robot of ``world`` (module docstring)."""
    from taskc.graph import goal_configuration

    check_initial_stance(world, q_init)
    check_goal_stance(world, q_init, goal_configuration(world))
    out: list[Constraint] = []
    for name, base in world.bases.items():
        if balance_mode(world, name) == "sliding":
            out += sliding_constraints(world, name, q_init)
            continue
        feet = feet_of(world, name)
        out += [foot_constraint(world, foot, q_init) for foot in feet]
        polygon = support_polygon(world, feet, q_init)
        out.append(ComInSupport(f"{name}/com in support", world.model, base.joint_id, polygon))
    return out


def stance_constraints(graph) -> list[Constraint]:
    """The balance constraints of ``graph`` (feet and centre of mass of every legged robot)."""
    return [c for c in graph.constraints.values() if c.kind in ("foot", "balance")]


def com_outside_feet(world, robot: str, q: np.ndarray) -> float:
    """How far ``robot``'s CoM at ``q`` is outside the support polygon of its feet where they are at ``q``
    (their poses put on the ground; <= 0 inside): the sliding balance, whose polygon moves."""
    polygon = PolygonEdges(support_polygon(world, feet_of(world, robot), q))  # forward kinematics at q
    com = robot_com(world.model, world.data, world.bases[robot].joint_id)
    return float(np.max(polygon.normals @ com[:2] - polygon.offsets))


def balance_violations(graph, q: np.ndarray) -> list[str]:
    """Why ``q`` is out of balance, one line per legged robot whose CoM is outside its support polygon
    (the polygon itself, not the planner's shrunk one; under ``balance: sliding`` the polygon of the feet
    where they are at ``q``); empty when balanced (for ``taskc check``)."""
    out = []
    for name in graph.world.bases:
        if balance_mode(graph.world, name) == "sliding":
            outside, what = com_outside_feet(graph.world, name, q), f"{name}/com over the sliding feet"
        else:
            constraint = graph.constraints.get(f"{name}/com in support")
            if constraint is None:
                continue
            outside, what = constraint.outside(q), constraint.name
        if outside > 0:
            out.append(f"{what}: the centre of mass is {outside:.4f} m outside the support polygon")
    return out
