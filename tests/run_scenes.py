"""Configurations of the pick-and-place scene for the runtime's tests, by inverse kinematics."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

ARM = np.arange(7)


def solve_ik(world, q, frame: str, target: pin.SE3, joints: np.ndarray = ARM) -> np.ndarray:
    """``q`` with ``joints`` moved so that ``frame`` reaches ``target``.

    Damped least squares on the LOCAL 6-D error ``log6(T_frame⁻¹ T_target)``, steps clipped
    to 0.2 rad and q clipped to the joint limits at each iteration.
    """
    q = q.copy()
    frame_id = world.model.getFrameId(frame)
    data = world.model.createData()
    for _ in range(300):
        pin.framesForwardKinematics(world.model, data, q)
        error = pin.log6(data.oMf[frame_id].inverse() * target).vector
        if np.linalg.norm(error) < 1e-10:
            break
        jacobian = pin.computeFrameJacobian(world.model, data, q, frame_id, pin.LOCAL)[:, joints]
        step = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + 1e-8 * np.eye(6), error)
        q[joints] += np.clip(step, -0.2, 0.2)
        q = world.clamp(q)
    assert np.linalg.norm(error) < 1e-8, "IK did not converge"
    return q


def pregrasp(world, distance: float) -> np.ndarray:
    """The arm above the cube's handle ``top_x``, the gripper ``distance`` back on its approach."""
    q = world.initial_configuration()
    handle = world.frame_pose(q, "cube/top_x")
    return solve_ik(
        world, q, "panda/gripper", handle * pin.SE3(np.eye(3), np.array([0.0, 0.0, -distance]))
    )


def looking_down(world, height: float, yaw: float) -> np.ndarray:
    """The wrist camera ``height`` above the cube's tag, looking at it, turned ``yaw`` about it."""
    q = world.initial_configuration()
    tag = world.frame_pose(q, "cube/tag0")
    T_tag_camera = pin.SE3(pin.rpy.rpyToMatrix(math.pi, 0.0, yaw), np.array([0.0, 0.0, height]))
    return solve_ik(world, q, "panda/wrist_camera", tag * T_tag_camera)
