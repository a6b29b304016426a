"""Arm motions of a recovery (:mod:`taskc.run.recovery`): braking while lifting, looking again.

Both are joint-space motions commanded through the run's
:class:`~taskc.run.control.CommandGuard` (limits), one command per control tick. Joint targets
come from :func:`solve_frame_pose`: damped Gauss-Newton on an arm's joints,
``Δq = Jᵀ (J Jᵀ + λ I)⁻¹ e`` with ``e = (p* - p, log(R* Rᵀ))`` in world-aligned axes (the frame
Jacobian ``LOCAL_WORLD_ALIGNED`` of the world model), clipped to the joint bounds.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from taskc.run.sim import JointCommand


@dataclass
class ArmMotion:
    """What a motion needs: the world model, the simulation, the guard, the control period, the
    current belief ``q`` (world layout; objects as estimated) and ``tick(t)``, called after each step."""

    world: object
    sim: object
    guard: object
    dt: float
    q_belief: np.ndarray
    tick: Callable[[float], None]

    def configuration(self) -> np.ndarray:
        """The belief with the robots' joints from the encoders."""
        q = np.array(self.q_belief, dtype=float)
        q[self.sim.q_index] = self.sim.measure().positions
        return q

    @property
    def rows(self) -> np.ndarray:
        """Rows of the commanded joints in the simulation's joint layout."""
        return np.array([self.sim.joint_names.index(n) for n in self.sim.commanded_joints], dtype=int)

    def follow(self, reference: Callable[[float], tuple[np.ndarray, np.ndarray]], duration_s: float) -> None:
        """Command ``reference(t) -> (positions, velocities)`` (commanded joints) for ``duration_s``."""
        ticks = max(round(duration_s / self.dt), 1)
        for k in range(1, ticks + 1):
            positions, velocities = self.guard.apply(*reference(k * self.dt))
            self.sim.apply(JointCommand(positions, velocities))
            self.sim.step(self.dt)
            self.tick(self.sim.time)


def arm_indices(world, robot: str) -> np.ndarray:
    """q indices of ``robot``'s joints that move (locked ones excluded)."""
    return np.array([i for i in world.robot_q[robot] if i not in world.locked_q], dtype=int)


def solve_frame_pose(world, q0: np.ndarray, frame: int, target: pin.SE3, joints: np.ndarray,
                     iterations: int = 100, damping: float = 1e-4) -> np.ndarray:
    """``q`` near ``q0`` (only ``joints`` moving) putting ``frame`` at ``target`` (module docstring)."""
    data = world.model.createData()
    q = np.array(q0, dtype=float)
    for _ in range(iterations):
        pin.framesForwardKinematics(world.model, data, q)
        current = data.oMf[frame]
        error = np.concatenate([target.translation - current.translation,
                                pin.log3(target.rotation @ current.rotation.T)])
        if np.linalg.norm(error) < 1e-6:
            break
        J = pin.computeFrameJacobian(world.model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)[:, joints]
        q[joints] += J.T @ np.linalg.solve(J @ J.T + damping * np.eye(6), error)
        q[joints] = np.clip(q[joints], world.lower[joints], world.upper[joints])
    return q


def _frame_pose(world, q: np.ndarray, frame: int) -> pin.SE3:
    data = world.model.createData()
    pin.framesForwardKinematics(world.model, data, q)
    return pin.SE3(data.oMf[frame])


def _smooth(duration_s: float) -> Callable[[float], tuple[float, float]]:
    """Rest-to-rest profile ``s = (1 - cos(pi t / T)) / 2`` and its rate, held at 1 after ``T``."""
    def profile(t: float) -> tuple[float, float]:
        if t >= duration_s:
            return 1.0, 0.0
        return 0.5 * (1.0 - np.cos(np.pi * t / duration_s)), 0.5 * np.pi / duration_s * np.sin(np.pi * t / duration_s)
    return profile


def brake_and_lift(arm: ArmMotion, gripper: str, lift_m: float, brake_s: float) -> None:
    """From the measured joint velocities ``v0``: ``q(t) = q0 + v0 (t - t²/2T) + s(t) Δq_lift``
    for ``t <= T = brake_s`` (velocity ``v0 (1 - t/T)`` plus the lift's), where ``Δq_lift`` raises
    ``gripper`` by ``lift_m`` along world z, its orientation kept."""
    world, sim = arm.world, arm.sim
    q0 = arm.configuration()
    frame = world.grippers[gripper].frame_id
    start = _frame_pose(world, q0, frame)
    up = solve_frame_pose(world, q0, frame, pin.SE3(start.rotation, start.translation + [0.0, 0.0, lift_m]),
                          arm_indices(world, gripper.split("/", 1)[0]))
    rows = arm.rows
    p0, lift = q0[sim.q_index[rows]], (up - q0)[sim.q_index[rows]]
    v0 = sim.measure().velocities[rows]
    profile = _smooth(brake_s)

    def reference(t: float) -> tuple[np.ndarray, np.ndarray]:
        s, rate = profile(t)
        return p0 + v0 * (t - t * t / (2 * brake_s)) + s * lift, v0 * (1 - t / brake_s) + rate * lift

    arm.follow(reference, brake_s)


def look_at(arm: ArmMotion, gripper: str, point: np.ndarray, distance_m: float, duration_s: float) -> bool:
    """Move ``gripper``'s arm so that its camera looks at ``point`` (world) from ``distance_m`` along
    its optical axis (``p = point - d z_camera``, orientation kept), rest to rest in ``duration_s``.
    False (nothing moves) when that arm has no camera."""
    world, sim = arm.world, arm.sim
    robot = gripper.split("/", 1)[0]
    spec_robot = next(r for r in world.spec.robots if r.name == robot)
    if spec_robot.camera is None:
        return False
    frame = world.frame_id(f"{robot}/{spec_robot.camera.name}")
    q0 = arm.configuration()
    rotation = _frame_pose(world, q0, frame).rotation
    q1 = solve_frame_pose(world, q0, frame, pin.SE3(rotation, np.asarray(point) - distance_m * rotation[:, 2]),
                          arm_indices(world, robot))
    rows = arm.rows
    start, delta = q0[sim.q_index[rows]], (q1 - q0)[sim.q_index[rows]]
    profile = _smooth(duration_s)

    def reference(t: float) -> tuple[np.ndarray, np.ndarray]:
        s, rate = profile(t)
        return start + s * delta, rate * delta

    arm.follow(reference, duration_s)
    return True
