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

A legged robot whose soles do not touch the ground at the initial configuration is
refused (:func:`check_initial_stance`): it would have to step, which taskc does not plan.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from taskc.errors import GraphError
from taskc.graph.constraints import Constraint, RelativePose
from taskc.graph.tolerances import PolygonEdges, exceeds
from taskc.world.feet import convex_hull

#: Metres: the CoM stays this far inside every edge of the support polygon.
SUPPORT_MARGIN = 0.03

#: Metres / radians: how far from the ground (height, tilt) a sole may be at the initial
#: configuration (spec poses are written to the mm; the planner projects it onto the ground).
STANCE_TOLERANCE = 2e-3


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
        """The robot's CoM in the world, from the joint placements in ``data`` (Pinocchio leaves a subtree's
        centre of mass ``data.com[j]`` in the frame of its root joint ``j``)."""
        pin.centerOfMass(self.model, data, pin.KinematicLevel.POSITION, True)
        return data.oMi[self.root_joint].act(data.com[self.root_joint])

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


def balance_constraints(world, q_init: np.ndarray) -> list[Constraint]:
    """The balance constraints of every floating-base robot of ``world`` (module docstring)."""
    check_initial_stance(world, q_init)
    out: list[Constraint] = []
    for name, base in world.bases.items():
        feet = [foot for foot in world.feet.values() if foot.robot == name]
        out += [foot_constraint(world, foot, q_init) for foot in feet]
        polygon = support_polygon(world, feet, q_init)
        out.append(ComInSupport(f"{name}/com in support", world.model, base.joint_id, polygon))
    return out


def balance_violations(graph, q: np.ndarray) -> list[str]:
    """Why ``q`` is out of balance, one line per legged robot whose CoM is outside its support polygon
    (the polygon itself, not the planner's shrunk one); empty when balanced (for ``taskc check``)."""
    out = []
    for name in graph.world.bases:
        constraint = graph.constraints.get(f"{name}/com in support")
        if constraint is None:
            continue
        outside = constraint.outside(q)
        if outside > 0:
            out.append(f"{constraint.name}: the centre of mass is {outside:.4f} m outside the support polygon")
    return out
