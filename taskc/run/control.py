"""Control: the bundle's PlaCo stacks at the control rate, turned into safe joint commands.

One :class:`SegmentController` per bundle segment holds a
:class:`~taskc.run.placo_stack.SegmentStack` per robot. Each tick ``k`` (from ``t[k]`` to
``t[k+1]``) it sets each PlaCo robot's joints to the encoders (closed loop on the joints),
places the measured frames from the estimate's ``q_measured`` (objects seen by vision,
other robots' grippers from their encoders), solves, and reads the robot's new joint
values as the position targets ``q*``; the velocity targets are ``(q* - q_encoders) / dt``.

With a calibration estimate (``calibration``: per robot, joint → offset ``δ̂``, from
:mod:`taskc.run.estimation`), each PlaCo robot is set to its *corrected* joints
``encoders + δ̂`` instead, so that its frames are where the estimate's measured frames (seen
through the same corrected kinematics) put them, and the posture task drives the arm to the
planned joints as they truly are; the targets are turned back into encoder values
(``q* - δ̂``) for the motors.

:class:`CommandGuard` stands between the solver and the motors: a target that is not
finite stops the run (:class:`UnsafeCommand`); positions are clamped to the joint limits
and velocities to the velocity limits (times the robot's ``velocity_scale``), and every
clamp is counted, so the supervisor never sends a NaN or a command outside the limits.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from taskc.control.bundle import Bundle, PostureTask, RelativePoseTask, SegmentData
from taskc.errors import TaskcError
from taskc.run.placo_stack import PlacoRobot, SegmentStack, build_placo_robot
from taskc.run.replay import world_pose_function
from taskc.world import World


class UnsafeCommand(TaskcError):
    """The controller produced a non-finite joint target: the run stops with the robot held where it is."""


class InfeasibleStack(TaskcError):
    """PlaCo found no solution satisfying the stack's hard constraints at this tick."""


@dataclass
class CommandGuard:
    """Clamp joint targets to position and velocity limits; refuse non-finite ones (module docstring)."""

    lower: np.ndarray
    upper: np.ndarray
    velocity_limit: np.ndarray
    position_clamps: int = 0
    velocity_clamps: int = 0
    worst_position_excess: float = 0.0
    worst_velocity_excess: float = 0.0
    joint_names: tuple[str, ...] = field(default_factory=tuple)

    @classmethod
    def for_joints(cls, world: World, joint_names: tuple[str, ...]) -> CommandGuard:
        """Limits of the world model's joints named ``"<robot>/<joint>"`` (velocity scaled per robot)."""
        model = world.model
        scales = {r.name: r.velocity_scale for r in world.spec.robots}
        lower, upper, velocity = [], [], []
        for name in joint_names:
            joint_id = model.getJointId(name)
            q_index, v_index = model.idx_qs[joint_id], model.idx_vs[joint_id]
            lower.append(model.lowerPositionLimit[q_index])
            upper.append(model.upperPositionLimit[q_index])
            velocity.append(model.velocityLimit[v_index] * scales[name.split("/", 1)[0]])
        return cls(np.array(lower), np.array(upper), np.array(velocity), joint_names=tuple(joint_names))

    def apply(self, positions: np.ndarray, velocities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if not (np.all(np.isfinite(positions)) and np.all(np.isfinite(velocities))):
            bad = [self.joint_names[i] for i in np.flatnonzero(~(np.isfinite(positions) & np.isfinite(velocities)))]
            raise UnsafeCommand(f"the controller produced a non-finite target for {', '.join(bad)}")
        clamped = np.clip(positions, self.lower, self.upper)
        excess = np.abs(clamped - positions)
        if excess.max(initial=0.0) > 0:
            self.position_clamps += 1
            self.worst_position_excess = max(self.worst_position_excess, float(excess.max()))
        limited = np.clip(velocities, -self.velocity_limit, self.velocity_limit)
        excess = np.abs(limited - velocities)
        if excess.max(initial=0.0) > 0:
            self.velocity_clamps += 1
            self.worst_velocity_excess = max(self.worst_velocity_excess, float(excess.max()))
        return clamped, limited


def build_robots(bundle: Bundle) -> dict[str, PlacoRobot]:
    """Every robot of the bundle rebuilt in PlaCo (from its URDF and the manifest alone)."""
    return {r.name: build_placo_robot(bundle.manifest, r.name) for r in bundle.manifest.robots}


@dataclass(frozen=True)
class Pace:
    """The fastest relative motion a segment's relative-pose tasks are asked to follow, and the
    largest slow-down allowed to keep to it (:func:`time_stretch`)."""

    speed_m_s: float
    angular_speed_rad_s: float
    max_stretch: int


def time_stretch(data: SegmentData, tasks: list[RelativePoseTask], pace: Pace) -> int:
    """How many times slower than planned a segment should run (1: as planned).

    ``ceil(max_k max(|Δp_k| / v_max, |Δθ_k| / ω_max) / Δt_k)`` over the references
    ``T*_a_b(t)`` of the segment's relative-pose tasks, clamped to ``[1, max_stretch]``: a
    visual-servoing task cannot follow a reference faster than its camera's rate and its gain
    allow (paper Fig. 9), so a segment whose planned relative motion is faster runs slower.
    """
    worst = 0.0
    dt = np.diff(data.t)
    for task in tasks:
        reference = data.array(task.reference.key)
        if len(reference) < 2:
            continue
        linear = np.linalg.norm(np.diff(reference[:, :3], axis=0), axis=1)
        dots = np.abs(np.sum(reference[1:, 3:] * reference[:-1, 3:], axis=1)).clip(0.0, 1.0)
        angular = 2.0 * np.arccos(dots)
        rate = np.maximum(linear / pace.speed_m_s, angular / pace.angular_speed_rad_s)
        worst = max(worst, float(np.max(rate[dt > 0] / dt[dt > 0], initial=0.0)))
    return int(min(pace.max_stretch, max(1, np.ceil(worst - 1e-9))))


def slowed(data: SegmentData, factor: int) -> SegmentData:
    """The segment's arrays re-timed ``factor`` times slower, at the same control rate.

    Sample ``j`` of the result is at the fractional tick ``u = j / factor`` of the original:
    times ``t0 + factor (t(u) - t0)``, every reference interpolated linearly in ``u`` (pose
    series ``x y z qx qy qz qw``: quaternion renormalized), the planned configuration ``q`` held
    at the tick before (an exact planned configuration).
    """
    times = data.t
    n = len(times)
    u = np.arange((n - 1) * factor + 1) / factor
    ticks = np.arange(n)
    arrays = {}
    for key in data.names():
        values = data.array(key)
        if key == "t":
            arrays[key] = times[0] + factor * (np.interp(u, ticks, times) - times[0])
        elif key == "q":
            arrays[key] = values[np.floor(u).astype(int)]
        elif values.ndim == 2 and len(values) == n:
            out = np.column_stack([np.interp(u, ticks, values[:, j]) for j in range(values.shape[1])])
            if "__T_a_b" in key or "__planned_" in key:
                out[:, 3:] /= np.linalg.norm(out[:, 3:], axis=1, keepdims=True)
            arrays[key] = out
        else:
            arrays[key] = values
    return SegmentData(arrays)


@dataclass(frozen=True)
class Join:
    """Where the arms start a segment against its plan, legitimately: ``offset`` (commanded-joint
    order, rad or m) is what the visual servoing of the segment before moved them off the plan;
    ``speed`` the joint speeds the joining motion may use (:func:`join_stretch`, :func:`joined`)."""

    offset: np.ndarray
    speed: np.ndarray


#: the largest slow-down :func:`join_stretch` asks for without a :class:`Pace`
MAX_JOIN_STRETCH = 8


def join_stretch(data: SegmentData, join: Join | None, max_stretch: int) -> int:
    """How many times slower the segment must run for :func:`joined` to bring the arms back to the plan
    within ``join.speed``: the joining motion's peak speed is ``1.5 |δ_j| / T`` (smoothstep over the
    segment's duration ``T``), so ``ceil(max_j 1.5 |δ_j| / (T v_j))``, clamped to ``[1, max_stretch]``."""
    duration = float(data.t[-1] - data.t[0])
    if join is None or duration <= 0:
        return 1
    worst = float(np.max(1.5 * np.abs(join.offset) / (duration * join.speed), initial=0.0))
    return int(min(max_stretch, max(1, np.ceil(worst - 1e-9))))


def joined(data: SegmentData, postures: list[PostureTask], offsets: dict[str, dict[str, float]]) -> SegmentData:
    """The posture references starting where the arms are and joining the plan by the segment's end.

    ``q*'(t) = q*(t) + (1 - s(τ)) δ`` with ``τ = (t - t0) / (t_N - t0)``, ``s(τ) = 3τ² - 2τ³``
    (zero speed at both ends), ``δ`` per robot and joint (``offsets``): after a servoed segment
    (a grasp that followed a slipped object) the arm can stand legitimately far off the plan;
    tracking the plan itself from there would first snap back at the posture gain, object in hand.
    """
    times = data.t
    span = float(times[-1] - times[0])
    tau = (times - times[0]) / span if span > 0 else np.ones_like(times)
    weight = 1.0 - (3.0 * tau**2 - 2.0 * tau**3)
    arrays = dict(data.arrays)
    for task in postures:
        for robot in task.robots:
            key = task.reference.keys[robot]
            if key not in data.arrays or arrays[key] is not data.arrays[key]:
                continue  # shared by two tasks: shifted once
            shifted = data.array(key).copy()
            for i, joint in enumerate(task.reference.joints[robot]):
                shifted[:, i] += weight * offsets.get(robot, {}).get(joint, 0.0)
            arrays[key] = shifted
    return SegmentData(arrays)


@dataclass(frozen=True)
class Anchor:
    """Where a released object stays while its gripper leaves it (a release segment).

    ``T`` is measured once the fingers have opened: ``T_carrier_object`` when another gripper
    (``carrier``) still holds the object (a change of hands), ``T_world_object`` when it rests on
    a surface (``carrier`` None). The release's relative task then regulates the leaving gripper
    against :meth:`pose`, not against the object as seen: a box that follows the gripper (a
    finger dragging it) shows no error when the gripper is regulated against the box itself,
    and the retreat carries it further; against the anchor the gripper retreats as planned.
    """

    object: str
    carrier: str | None
    T: pin.SE3

    @classmethod
    def measured(cls, obj: str, carrier: str | None, q_measured: np.ndarray, pose) -> Anchor:
        """The anchor of ``obj`` at ``q_measured`` (``pose(name, q)``: world poses, as in the stacks)."""
        T_world_object = pose(obj, q_measured)
        if carrier is not None:
            return cls(obj, carrier, pose(carrier, q_measured).actInv(T_world_object))
        return cls(obj, None, T_world_object)

    def pose(self, q_measured: np.ndarray, pose) -> pin.SE3:
        """``T_world_object`` where the object is taken to be: world-fixed, or moving with its carrier."""
        return self.T if self.carrier is None else pose(self.carrier, q_measured) * self.T

    def drift(self, q_measured: np.ndarray, pose) -> tuple[float, float]:
        """How far (m, rad) the object measured in ``q_measured`` stands from the anchor."""
        anchor, measured = self.pose(q_measured, pose), pose(self.object, q_measured)
        return (float(np.linalg.norm(measured.translation - anchor.translation)),
                float(np.linalg.norm(pin.log3(anchor.rotation.T @ measured.rotation))))


class SegmentController:
    """The stacks of one bundle segment, one per robot, stepped tick by tick (module docstring)."""

    def __init__(self, world: World, bundle: Bundle, index: int, robots: dict[str, PlacoRobot],
                 commanded_joints: tuple[str, ...], pace: Pace | None = None, join: Join | None = None):
        self.world = world
        self.segment = bundle.segments[index]
        self.servoed = [t for t in self.segment.tasks if isinstance(t, RelativePoseTask)]
        # commanded joint "<robot>/<joint>" -> (robot, joint)
        self.command_map = [tuple(name.split("/", 1)) for name in commanded_joints]
        data = bundle.segment_data(index)
        #: how many times slower than planned the segment runs (:func:`time_stretch`, :func:`join_stretch`)
        self.stretch = max(1 if pace is None else time_stretch(data, self.servoed, pace),
                           join_stretch(data, join, MAX_JOIN_STRETCH if pace is None else pace.max_stretch))
        #: the planned arrays, re-timed (``reference`` and the entry check read this plan)
        self.plan = data if self.stretch == 1 else slowed(data, self.stretch)
        self.data = self.plan
        if join is not None and np.any(join.offset):
            offsets: dict[str, dict[str, float]] = {}
            for (robot, joint), value in zip(self.command_map, join.offset, strict=True):
                offsets.setdefault(robot, {})[joint] = float(value)
            postures = [t for t in self.segment.tasks if isinstance(t, PostureTask)]
            self.data = joined(self.plan, postures, offsets)
        self.times = self.data.t
        self.robots = robots
        self.stacks = {name: SegmentStack(robot, self.segment, self.data, bundle.manifest)
                       for name, robot in robots.items()}
        #: a change of hands between robots (:meth:`_hand_change`): the holding robot takes a share of the grasp
        self.hand_change = self._hand_change()
        if self.hand_change is not None:
            receiver, holder, gripper, task = self.hand_change
            self.stacks[holder].add_carry(task, gripper)
        #: the order the stacks are stepped in: a receiving robot before the robot that carries the object to it
        self.order = sorted(self.stacks, key=lambda name: self.hand_change is not None
                            and name == self.hand_change[1])
        self.pose = world_pose_function(world)
        self._limits: dict[str, dict[str, tuple[float, float]]] = {}
        #: a release's object held where the fingers opened (:class:`Anchor`; set by the supervisor)
        self.anchor: Anchor | None = None

    def _hand_change(self) -> tuple[str, str, str, RelativePoseTask] | None:
        """``(receiving robot, holding robot, holding gripper, receiving task)`` when this segment is a grasp of an
        object that a gripper of another robot holds; None otherwise.

        The receiving arm's relative task ``T_gripper_object`` alone cannot close an error along a direction in
        which that arm is singular (a stretched elbow at the end of its reach: the box flip's hand change); the
        object, in the other hand, can be brought there. The holding robot therefore gets the same relative
        task on its held object (:meth:`SegmentStack.add_carry`), stepped after the receiving robot's, against
        the receiving gripper where that robot's damped step aims it: the object moves with its plan plus what
        the damping left out (nothing, away from a singularity). A step the receiving arm falls short of for
        its velocity limits is not taken over (the object would be pushed off its plan towards the hand).
        """
        roles = self.segment.roles
        if self.segment.kind != "grasp" or roles.object is None:
            return None
        holders = [gripper for gripper, handle in roles.held_at_start if handle.split("/", 1)[0] == roles.object]
        for task in self.servoed:
            if task.frame_a.kind != "robot" or task.frame_b.kind != "measured" or task.frame_b.name != roles.object:
                continue
            for gripper in holders:
                holder = gripper.split("/", 1)[0]
                if holder != task.robot and holder in self.stacks:
                    return task.robot, holder, gripper, task
        return None

    def anchored(self, q_measured: np.ndarray) -> np.ndarray:
        """``q_measured`` with the anchored object at its :class:`Anchor` pose (unchanged without one)."""
        if self.anchor is None:
            return q_measured
        q = q_measured.copy()
        self.world.set_object_pose(q, self.anchor.object, self.anchor.pose(q_measured, self.pose))
        return q

    @property
    def ticks(self) -> int:
        return len(self.times)

    def within_limits(self, robot: str, encoders: dict[str, float]) -> dict[str, float]:
        """Encoder values clamped into the PlaCo model's joint limits.

        A joint pushed a hair past its limit (contact, gravity) would make the hard limit
        constraint infeasible; the solver starts from the nearest admissible value instead.
        """
        limits = self._limits.get(robot)
        if limits is None:
            wrapper = self.robots[robot].wrapper
            limits = self._limits[robot] = {joint: tuple(wrapper.get_joint_limits(joint)) for joint in encoders}
        return {joint: min(max(value, limits[joint][0]), limits[joint][1]) for joint, value in encoders.items()}

    def _set_encoders(self, encoders: dict[str, dict[str, float]]) -> None:
        for name, robot in self.robots.items():
            robot.set_joints(self.within_limits(name, encoders[name]))

    @staticmethod
    def corrected(encoders: dict[str, dict[str, float]], calibration: dict | None) -> dict[str, dict[str, float]]:
        """Per robot, ``encoders + δ̂`` (``calibration``: robot -> joint -> offset; none: the encoders)."""
        if not calibration:
            return encoders
        return {robot: {joint: value + calibration.get(robot, {}).get(joint, 0.0) for joint, value in joints.items()}
                for robot, joints in encoders.items()}

    def start(self, q_measured: np.ndarray, encoders: dict[str, dict[str, float]],
              calibration: dict | None = None) -> None:
        """Segment entry: the robots at their (corrected) encoders, held frames at the measured grasps,
        frozen references."""
        self._set_encoders(self.corrected(encoders, calibration))
        q_measured = self.anchored(q_measured)
        for stack in self.stacks.values():
            stack.start(q_measured, self.pose)

    def targets(self, k: int, q_measured: np.ndarray, encoders: dict[str, dict[str, float]],
                calibration: dict | None = None) -> np.ndarray:
        """Position targets (encoder values) of the commanded joints for ``t[min(k + 1, N - 1)]``.

        Past the last tick the final reference is held (``k`` is clamped to ``N - 2``) and the measured frames
        are no longer moved ahead along the plan (it has ended: a carrying arm would otherwise move the
        object on by the last tick's planned motion at every tick of the settle phase).
        """
        hold = k > self.ticks - 2
        k = min(k, self.ticks - 2)
        joints = self.corrected(encoders, calibration)
        q_measured = self.anchored(q_measured)
        for name in self.order:
            stack = self.stacks[name]
            if self.hand_change is not None and name == self.hand_change[1]:
                receiver, _, _, task = self.hand_change
                receiving = self.stacks[receiver]
                rel = next(rel for rel in receiving.relative if rel.entry.name == task.name)
                # where the receiving gripper aims this tick: the object (as that stack placed it) at the damped
                # target; the carrying arm moves the object by what the damping left out of the full target
                aimed = receiving.robot.world_pose(rel.frame_b) * pin.SE3(rel.task.T_a_b).inverse()
                stack.carry(aimed, rel.target)
            stack.refresh_held(q_measured, self.pose)
            try:
                stack.step(k, q_measured, self.pose, self.within_limits(name, joints[name]), hold)
            except RuntimeError as error:  # PlaCo's QPError
                raise InfeasibleStack(f"robot `{name}`, segment {self.segment.index} ({self.segment.transition})"
                                      f", tick {k}: {error}") from None
        calibration = calibration or {}
        return np.array([self.robots[robot].wrapper.get_joint(joint) - calibration.get(robot, {}).get(joint, 0.0)
                         for robot, joint in self.command_map])

    def task_errors(self) -> dict[str, tuple[float, float]]:
        """Position (m) and orientation (rad) error of every relative-pose task, by task name."""
        out = {}
        for stack in self.stacks.values():
            out.update(stack.errors())
        return out

    def reference(self, k: int) -> np.ndarray:
        """The planned world configuration at tick ``k`` (clamped to the segment)."""
        return self.data.q[min(k, self.ticks - 1)]
