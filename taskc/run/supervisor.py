"""The supervisor: a state machine over the bundle's segments, and the failure causes.

For each segment, in order (paper V, Fig. 7)::

    ENTRY ──▶ PRE-ACTION ──▶ RUN ──▶ SETTLE ──▶ POST-ACTION ──▶ next segment
      │            │           │         │            │
      └────────────┴───────────┴─────────┴────────────┴──▶ STOP (failure: cause, segment, message)

* **entry**: the estimated state is the segment's source state and the robots' joints lie
  within the bundle's ``entry_condition.q_tolerance`` of the reference at ``t = 0``, shifted
  by what the previous segment's visual servoing moved them (``servo_offset``: a grasp that
  followed a slipped object ends legitimately off the plan, by up to ~0.7 rad on a joint near
  a singular wrist or shoulder). A segment entered farther than the tolerance from the plan
  (so, legitimately, after servoing) has its posture references start where the arms are and
  join the plan by its end (:func:`taskc.run.control.joined`, re-timed slower if the joining
  would exceed ``join_speed_fraction`` of a joint's velocity limit) instead of snapping back
  at the posture gain, object in hand; nearer, the posture closes the gap as before;
* **pre-action / post-action**: the gripper actions of the bundle (open / close); after a
  close the supervisor waits until the fingers stop (contact wait) and checks that they
  stopped on something (not at their closed value): the object is then *held*
  (estimation moves it with the gripper; ``grasp_mode="fixed"`` attaches it); after an open
  it waits for the fingers and the object is released;
* **run**: one control tick per bundle tick (control rate), the physics stepped in between;
  a segment whose relative-pose references move faster than ``relative_speed_m_s`` /
  ``relative_angular_speed_rad_s`` is re-timed slower (at most ``max_time_stretch`` times,
  :func:`taskc.run.control.time_stretch`): visual servoing cannot follow a reference faster than its camera's
  rate and its gain allow (the paper's Fig. 9 remark), and a short approach planned in 0.13 s
  leaves the gripper centimetres behind when the fingers close;
* **settle**: the last reference is held until every relative-pose task error is within the
  end condition's tolerances, or ``settle_s`` has passed.

Failures, checked every tick: a held object's fingers moving off their grasp opening
(``object_dropped``), a closed gripper with nothing in it (``object_left_behind``), a
relative-pose task error beyond ``error_bound_m`` / ``error_bound_rad`` after settling
(``error_beyond_bound``), a simulation blow-up, a non-finite command
(``limit_violation``), an entry check failing (``entry_check_failed``), a visual-servoing
task without a measurement for ``vision_timeout_s`` of an object it must find, one not held
(``vision_lost``; a held object unseen follows its gripper at its last measured grasp). Task and tracking errors
are logged every ``error_log_period_s`` (the plots), the true configuration every
``record_period_s`` (the HTML animation). On a failure the robot
is commanded to hold its measured joints (zero velocity) and the run stops.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from taskc.control.bundle import Bundle, BundleSegment, GripperAction, RelativePoseTask
from taskc.run.control import (
    Anchor,
    CommandGuard,
    InfeasibleStack,
    Join,
    Pace,
    SegmentController,
    UnsafeCommand,
    build_robots,
)
from taskc.run.estimation import Estimate, Estimator
from taskc.run.placo_stack import pose_error
from taskc.run.report import FailureCause
from taskc.run.retreat import Retreat
from taskc.run.sim import JointCommand, JointMeasurement, Simulation, SimulationBlowUp
from taskc.world import World


@dataclass(frozen=True)
class SupervisorSettings:
    """Bounds and waits of the state machine (module docstring); lengths in m, angles in rad, times in s."""

    settle_s: float = 0.5
    gripper_wait_s: float = 1.0
    finger_speed_at_rest: float = 1e-3
    finger_drop_margin_m: float = 4e-3
    empty_grasp_margin_m: float = 1e-3
    error_bound_m: float = 0.01
    error_bound_rad: float = 0.1
    vision_timeout_s: float = 1.0
    record_period_s: float = 0.04
    error_log_period_s: float = 0.01
    #: a segment with relative-pose tasks whose references move faster than these is re-timed
    #: slower, at most ``max_time_stretch`` times
    relative_speed_m_s: float = 0.1
    relative_angular_speed_rad_s: float = 1.0
    max_time_stretch: int = 8
    #: the joining motion after a servoed segment (:class:`taskc.run.control.Join`) uses at most this
    #: fraction of each joint's velocity limit (the segment is re-timed slower if needed)
    join_speed_fraction: float = 0.5


@dataclass
class Failure:
    segment: int | None
    cause: FailureCause
    message: str


@dataclass
class SegmentLog:
    """What happened on one segment (the report is written from these)."""

    index: int
    transition: str
    kind: str
    planned_duration_s: float
    visual_servoing: bool
    t_start: float = 0.0
    t_end: float = 0.0
    ok: bool = False
    state_reached: str | None = None
    #: per relative-pose task: (t, measured position error, measured angle error, true position, true angle)
    task_errors: dict[str, list[tuple[float, float, float, float, float]]] = field(default_factory=dict)
    final_task_error: tuple[float, float] | None = None


@dataclass
class RunLog:
    segments: list[SegmentLog] = field(default_factory=list)
    failure: Failure | None = None
    tick_wall_s: list[float] = field(default_factory=list)
    #: executed motion, ground truth: (t, world configuration)
    trajectory: list[tuple[float, np.ndarray]] = field(default_factory=list)
    #: (t, max |q_encoders - q_plan| over robot joints)
    tracking_error: list[tuple[float, float]] = field(default_factory=list)
    guard: CommandGuard | None = None
    commands: int = 0


class Supervisor:
    """Runs a bundle on a simulation through vision, estimation and control (module docstring).

    ``vision(t) -> list of observations`` is called every tick (it renders or draws at its
    own rate and returns what arrived); ``on_tick(segment, k)`` hooks fault injection
    (drops) and progress, ``on_grasp(segment, gripper, object)`` slips, ``on_record(t, q)`` a live
    viewer (the executed configuration, about 25 times per simulated second).
    ``use_vision=False`` is the ``--no-vs`` baseline. ``estimator``: one to go on with (a
    recovery attempt keeps the run's estimator); by default a new one.
    """

    def __init__(self, world: World, graph, bundle: Bundle, sim: Simulation, vision: Callable[[float], list],
                 *, use_vision: bool = True, settings: SupervisorSettings | None = None,
                 on_tick: Callable[[int, int], None] | None = None,
                 on_grasp: Callable[[int, str, str], None] | None = None,
                 on_record: Callable[[float, np.ndarray], None] | None = None,
                 estimator: Estimator | None = None):
        self.world, self.graph, self.bundle, self.sim = world, graph, bundle, sim
        self.vision = vision
        self.use_vision = use_vision
        self.settings = settings or SupervisorSettings()
        self.on_tick = on_tick
        self.on_grasp = on_grasp
        self.on_record = on_record
        self.robots = build_robots(bundle)
        self.estimator = estimator or Estimator(world, graph, sim.q_index, use_vision=use_vision)
        self.guard = CommandGuard.for_joints(world, sim.commanded_joints)
        self.log = RunLog(guard=self.guard)
        self.dt = float(bundle.manifest.control.dt)
        self.held: dict[str, str] = {}  # object -> gripper
        self.grip_opening: dict[str, np.ndarray] = {}  # gripper -> finger positions when it closed on the object
        self.finger_rows = {g: self._finger_rows(g) for g in world.grippers}
        self.robot_rows = {name: [(k, n.split("/", 1)[1]) for k, n in enumerate(sim.joint_names)
                                  if n.split("/", 1)[0] == name] for name in world.robot_q}
        self.plan_robot_q = np.concatenate([world.robot_q[n] for n in world.robot_q])
        self._last_record = -np.inf
        self._last_error_log = -np.inf
        self.measurement: JointMeasurement = sim.measure()
        self.estimate: Estimate | None = None
        #: commanded joints' offset from the plan that the last segment's visual servoing made (:meth:`_entry_ok`)
        self.servo_offset = np.zeros(len(sim.commanded_joints))
        #: a release's object where the fingers opened (:meth:`_release_anchor`, :meth:`_stayed_put`)
        self.released: Anchor | None = None

    def _finger_rows(self, gripper: str) -> np.ndarray:
        robot, name = gripper.split("/", 1)
        spec_robot = next(r for r in self.world.spec.robots if r.name == robot)
        joints = next(g for g in spec_robot.grippers if g.name == name).joints
        return np.array([self.sim.joint_names.index(f"{robot}/{j.joint}") for j in joints], dtype=int)

    # ---------------------------------------------------------------- the run

    def run(self, progress: Callable[[int, BundleSegment], None] | None = None) -> RunLog:
        first = self.bundle.segment_data(0).q[0]
        self.estimator.reset(first, self.bundle.segments[0].source_state)
        self.measurement = self.sim.measure()
        self.estimate = self.estimator.update(self.sim.time, self.measurement.positions, [],
                                              [self.bundle.segments[0].source_state])
        try:
            for index, segment in enumerate(self.bundle.segments):
                if progress is not None:
                    progress(index, segment)
                if not self._segment(index, segment):
                    break
        except SimulationBlowUp as error:
            self._fail(self._current, FailureCause.SIMULATION_BLOWUP, str(error))
        except UnsafeCommand as error:
            self._fail(self._current, FailureCause.LIMIT_VIOLATION, str(error))
        except InfeasibleStack as error:
            self._fail(self._current, FailureCause.CONTROL_INFEASIBLE, str(error))
        self._record(force=True)
        return self.log

    @property
    def _current(self) -> int | None:
        return self.log.segments[-1].index if self.log.segments else None

    def _segment(self, index: int, segment: BundleSegment) -> bool:
        vs = segment.visual_servoing.used and self.use_vision
        log = SegmentLog(index, segment.transition, segment.kind, segment.duration_s, vs, t_start=self.sim.time)
        self.log.segments.append(log)
        settings = self.settings
        self._tick_estimate([segment.source_state], project=True)
        gap = self._joint_gap(self.bundle.segment_data(index).q[0])
        if not self._entry_ok(index, segment, gap):
            return False
        # far off the plan (legitimately: _entry_ok), the posture joins it instead of snapping back; so does
        # a release's at any distance: snapping back at the posture gain swings the open fingers around the
        # object they leave (box-flip trial 176: ±20 mm in 0.2 s after a hand-change grasp 0.18 rad off)
        far = np.abs(gap).max(initial=0.0) > segment.entry_condition.q_tolerance
        join = Join(gap if far or segment.kind == "release" else np.zeros_like(gap),
                    self.guard.velocity_limit * settings.join_speed_fraction)
        controller = SegmentController(self.world, self.bundle, index, self.robots, self.sim.commanded_joints,
                                       Pace(settings.relative_speed_m_s, settings.relative_angular_speed_rad_s,
                                            settings.max_time_stretch), join)
        candidates = [segment.source_state, segment.target_state]
        if not self._gripper_actions(index, segment.gripper_actions.at_start, candidates):
            return False
        self._tick_estimate(candidates)
        self.released = self._release_anchor(segment, controller)
        retreat = self._retreat(segment, controller, self.released)
        controller.anchor = retreat.anchor(0) if retreat is not None else self.released
        controller.start(self.estimate.q_measured, self._encoders(), self.estimate.calibration)
        last_measured = {task.name: self.sim.time for task in controller.servoed}
        for k in range(controller.ticks - 1):
            if self.on_tick is not None:
                self.on_tick(index, k // controller.stretch)  # the bundle's tick
            if retreat is not None:
                controller.anchor = retreat.anchor(k)
            self._control_tick(controller, k, candidates, log)
            if not self._held_ok(index):
                return False
            if vs and not self._vision_ok(index, controller, last_measured):
                return False
        settle_end = self.sim.time + self.settings.settle_s
        if retreat is not None:
            controller.anchor = retreat.anchor(controller.ticks - 1)
        end = segment.end_condition
        while True:
            errors = controller.task_errors()
            if all(p <= end.position_tolerance and a <= end.orientation_tolerance for p, a in errors.values()) \
                    or self.sim.time >= settle_end:
                break
            self._control_tick(controller, controller.ticks - 1, candidates, log)
            if not self._held_ok(index):
                return False
        log.final_task_error = self._final_task_error(controller)
        errors = controller.task_errors()
        worst = max(errors.values(), key=lambda e: e[0], default=None)
        if worst is not None and (worst[0] > self.settings.error_bound_m or worst[1] > self.settings.error_bound_rad):
            self._fail(index, FailureCause.ERROR_BEYOND_BOUND,
                       f"segment {index} ({segment.transition}): task error {worst[0] * 1e3:.1f} mm / "
                       f"{np.degrees(worst[1]):.1f}° after settling (bound {self.settings.error_bound_m * 1e3:.0f} mm"
                       f" / {np.degrees(self.settings.error_bound_rad):.0f}°)")
            return False
        if not self._stayed_put(index, segment, controller):
            return False
        if not self._gripper_actions(index, segment.gripper_actions.at_end, candidates):
            return False
        self._tick_estimate([segment.target_state, segment.source_state], project=True)
        # what this segment's servoing moved the arms by (a posture-tracked segment ends on the plan)
        self.servo_offset = self._joint_gap(controller.reference(controller.ticks - 1)) if vs and controller.servoed \
            else np.zeros_like(self.servo_offset)
        log.state_reached = self.estimate.state
        log.t_end = self.sim.time
        log.ok = True
        return True

    # ---------------------------------------------------------------- one tick

    def _encoders(self) -> dict[str, dict[str, float]]:
        positions = self.measurement.positions
        return {name: {joint: float(positions[k]) for k, joint in rows} for name, rows in self.robot_rows.items()}

    def _tick_estimate(self, candidates: list[str], project: bool = False) -> float:
        """Poll vision, read the encoders, update the estimate; returns the wall time of the update alone."""
        observations = self.vision(self.sim.time) if self.use_vision else []
        self.measurement = self.sim.measure()
        started = time.perf_counter()
        self.estimate = self.estimator.update(self.sim.time, self.measurement.positions, observations, candidates,
                                              project)
        return time.perf_counter() - started

    def _control_tick(self, controller: SegmentController, k: int, candidates: list[str], log: SegmentLog) -> None:
        """One tick; its wall time (estimation + PlaCo solve + guard, without rendering) goes to the log."""
        estimation_s = self._tick_estimate(candidates)
        started = time.perf_counter()
        targets = controller.targets(k, self.estimate.q_measured, self._encoders(), self.estimate.calibration)
        current = self.measurement.positions[self._commanded_rows]
        positions, velocities = self.guard.apply(targets, (targets - current) / self.dt)
        self.sim.apply(JointCommand(positions, velocities))
        self.log.commands += 1
        self.log.tick_wall_s.append(estimation_s + time.perf_counter() - started)
        logging = self.sim.time - self._last_error_log >= self.settings.error_log_period_s
        if logging:
            self._log_task_errors(controller, k, log)
            self._last_error_log = self.sim.time
        self.sim.step(self.dt)
        self._record()
        if logging:
            reference = controller.reference(k + 1)
            error = np.abs(self.measurement.positions - reference[self.sim.q_index])
            self.log.tracking_error.append((self.sim.time, float(error[self._commanded_rows].max(initial=0.0))))

    @property
    def _commanded_rows(self) -> np.ndarray:
        if not hasattr(self, "_rows"):
            self._rows = np.array([self.sim.joint_names.index(n) for n in self.sim.commanded_joints], dtype=int)
        return self._rows

    def _log_task_errors(self, controller: SegmentController, k: int, log: SegmentLog) -> None:
        """Per relative-pose task: the error the controller sees (measured) and the true one (simulation)."""
        if not controller.servoed:
            return
        reference_k = min(k, controller.ticks - 1)
        truth = self._true_configuration()
        for task in controller.servoed:
            target = pin.XYZQUATToSE3(controller.data.array(task.reference.key)[reference_k])
            measured = self._relative(task, self.estimate.q_measured)
            true = self._relative(task, truth)
            e_measured = pin.log6(measured.actInv(target)).vector
            e_true = pin.log6(true.actInv(target)).vector
            log.task_errors.setdefault(task.name, []).append(
                (self.sim.time, float(np.linalg.norm(e_measured[:3])), float(np.linalg.norm(e_measured[3:])),
                 float(np.linalg.norm(e_true[:3])), float(np.linalg.norm(e_true[3:]))))

    def _relative(self, task: RelativePoseTask, q: np.ndarray) -> pin.SE3:
        """``T_a_b`` of ``task`` in the world model at ``q`` (held frames: the object itself)."""
        world = self.world
        world.forward(q)
        return pin.SE3(world.data.oMf[world.frame_id(task.frame_a.name)]).actInv(
            pin.SE3(world.data.oMf[world.frame_id(task.frame_b.name)]))

    def _final_task_error(self, controller: SegmentController) -> tuple[float, float] | None:
        """True error of the segment's relative-pose task against its last reference (worst task)."""
        if not controller.servoed:
            return None
        truth = self._true_configuration()
        worst = None
        for task in controller.servoed:
            target = pin.XYZQUATToSE3(controller.data.array(task.reference.key)[-1])
            value = pose_error(self._relative(task, truth), target)
            if worst is None or value[0] > worst[0]:
                worst = value
        return worst

    def _true_configuration(self) -> np.ndarray:
        """The simulated world configuration (ground truth; for logs and reports only, never for control)."""
        q = self.estimate.q_measured.copy() if self.estimate is not None else self.world.initial_configuration()
        q[self.sim.q_index] = self.sim.true_positions()
        for name, pose in self.sim.object_poses().items():
            self.world.set_object_pose(q, name, pose)
        return q

    def record(self) -> None:
        """Log the true configuration now if ``record_period_s`` has passed (outside the loop: recovery)."""
        self._record()

    def _record(self, force: bool = False) -> None:
        """Log the true configuration every ``record_period_s`` (``force``: now), once per instant: the
        animation's times increase strictly (a run that ends on a recording tick is not logged twice)."""
        if self.log.trajectory and self.sim.time <= self.log.trajectory[-1][0]:
            return
        if force or self.sim.time - self._last_record >= self.settings.record_period_s:
            q = self._true_configuration()
            self.log.trajectory.append((self.sim.time, q))
            self._last_record = self.sim.time
            if self.on_record is not None:
                self.on_record(self.sim.time, q)

    # ---------------------------------------------------------------- checks

    def _joint_gap(self, planned_q: np.ndarray) -> np.ndarray:
        """Commanded joints (encoders, calibration estimate added) minus their values in ``planned_q``."""
        joints = self.estimate.q_measured[self.sim.q_index]
        return (joints - planned_q[self.sim.q_index])[self._commanded_rows]

    def _entry_ok(self, index: int, segment: BundleSegment, gap: np.ndarray) -> bool:
        """The arms (``gap``: off the plan at ``t = 0``) within the entry tolerance, once what the last
        segment's visual servoing moved them by (``servo_offset``: a grasp following a slipped object) is
        counted as intended."""
        gap = np.abs(gap - self.servo_offset)
        tolerance = segment.entry_condition.q_tolerance
        if gap.max(initial=0.0) > tolerance:
            joint = self.sim.commanded_joints[int(np.argmax(gap))]
            self._fail(index, FailureCause.ENTRY_CHECK_FAILED,
                       f"segment {index} ({segment.transition}) starts with joint `{joint}` {gap.max():.3f} "
                       f"from its reference{' shifted by the servoing before' if np.any(self.servo_offset) else ''} "
                       f"(entry tolerance {tolerance:g})")
            return False
        return True

    def _release_anchor(self, segment: BundleSegment, controller: SegmentController) -> Anchor | None:
        """A release's object where the fingers opened: in the gripper still holding it, or in the world."""
        obj = segment.roles.object
        if segment.kind != "release" or obj is None or obj not in self.world.objects:
            return None
        # the gripper that still holds it at the segment's end (the plan's roles: the supervisor's
        # ``held`` keeps one gripper per object, the last to close)
        carrier = next((gripper for gripper, handle in segment.roles.held_at_end
                        if gripper != segment.roles.gripper and handle in self.world.handles
                        and self.world.handles[handle].object == obj), None)
        return Anchor.measured(obj, carrier, self.estimate.q_measured, controller.pose)

    def _retreat(self, segment: BundleSegment, controller: SegmentController,
                 released: Anchor | None) -> Retreat | None:
        """The release's retreat from the grasp the gripper holds (:mod:`taskc.run.retreat`); None without
        an object, or without a task regulating the leaving gripper against it."""
        if released is None:
            return None
        task = next((t for t in controller.servoed
                     if (t.frame_a.name, t.frame_b.name) == (segment.roles.gripper, released.object)), None)
        if task is None:
            return None
        q, pose = self.estimate.q_measured, controller.pose
        return Retreat.measured(released, controller.data.array(task.reference.key), pose(task.frame_a.name, q),
                                released.pose(q, pose))

    def _stayed_put(self, index: int, segment: BundleSegment, controller: SegmentController) -> bool:
        """After a release onto a surface: the object (as measured) within the error bound of where the
        fingers opened. (Released into another hand, a grasp that moved is re-measured by that hand's
        next servoed segment: not a failure here.)"""
        anchor = self.released
        if anchor is None or anchor.carrier is not None:
            return True
        moved, turned = anchor.drift(self.estimate.q_measured, controller.pose)
        bound_m, bound_rad = self.settings.error_bound_m, self.settings.error_bound_rad
        if moved > bound_m or turned > bound_rad:
            self._fail(index, FailureCause.ERROR_BEYOND_BOUND,
                       f"segment {index} ({segment.transition}): `{anchor.object}` moved {moved * 1e3:.1f} mm / "
                       f"{np.degrees(turned):.1f}° while the gripper left it (bound {bound_m * 1e3:.0f} mm / "
                       f"{np.degrees(bound_rad):.0f}°)")
            return False
        return True

    def _held_ok(self, index: int) -> bool:
        for obj, gripper in self.held.items():
            opening = self.measurement.positions[self.finger_rows[gripper]]
            moved = float(np.abs(opening - self.grip_opening[gripper]).max(initial=0.0))
            if moved > self.settings.finger_drop_margin_m:
                self._fail(index, FailureCause.OBJECT_DROPPED,
                           f"`{obj}` left gripper `{gripper}`: its fingers moved {moved * 1e3:.1f} mm from "
                           "their grasp opening")
                return False
        return True

    def _vision_ok(self, index: int, controller: SegmentController, last: dict[str, float]) -> bool:
        ages = self.estimate.age_s
        for task in controller.servoed:
            if task.measurement != "vision":
                continue
            # A held object unseen moves with its gripper at its last measured grasp (eq. 6): only
            # an object the task must find (not in a hand) is lost without a measurement.
            objects = [f.name for f in (task.frame_a, task.frame_b)
                       if f.name in self.world.objects and f.name not in self.held]
            age = min((ages.get(o, np.inf) for o in objects), default=0.0)
            if age <= self.settings.vision_timeout_s:
                last[task.name] = self.sim.time
            elif self.sim.time - last[task.name] > self.settings.vision_timeout_s:
                self._fail(index, FailureCause.VISION_LOST,
                           f"visual-servoing task `{task.name}` had no measurement of {', '.join(objects)} for "
                           f"{self.settings.vision_timeout_s:g} s")
                return False
        return True

    # ---------------------------------------------------------------- grippers

    def _gripper_actions(self, index: int, actions: list[GripperAction], candidates: list[str]) -> bool:
        for action in actions:
            self.sim.command_gripper(action.gripper, action.command)
            self._wait_fingers(action.gripper, candidates)
            segment = self.bundle.segments[index]
            if action.command == "close":
                obj = segment.roles.object
                opening = self.measurement.positions[self.finger_rows[action.gripper]]
                closed = np.array(list(action.joints.values()))
                if obj is None:
                    continue
                if float(np.abs(opening - closed).max(initial=0.0)) < self.settings.empty_grasp_margin_m:
                    self._fail(index, FailureCause.OBJECT_LEFT_BEHIND,
                               f"gripper `{action.gripper}` closed on nothing: `{obj}` is not between its fingers")
                    return False
                if self.sim.settings.grasp_mode == "fixed":
                    self.sim.attach(action.gripper, obj)
                self.held[obj] = action.gripper
                self.grip_opening[action.gripper] = opening.copy()
                self.estimator.grasped(obj, action.gripper)
                if self.on_grasp is not None:
                    self.on_grasp(index, action.gripper, obj)
            else:
                for obj, gripper in list(self.held.items()):
                    if gripper == action.gripper:
                        if self.sim.settings.grasp_mode == "fixed":
                            self.sim.detach(gripper)
                        del self.held[obj]
                        self.grip_opening.pop(gripper, None)
                        self.estimator.released(obj)
        return True

    def _wait_fingers(self, gripper: str, candidates: list[str]) -> None:
        """Step (robot holding its joints) until ``gripper``'s fingers stop, or ``gripper_wait_s`` passes."""
        rows = self.finger_rows[gripper]
        hold = self.measurement.positions[self._commanded_rows]
        end = self.sim.time + self.settings.gripper_wait_s
        moving_since = self.sim.time
        while self.sim.time < end:
            self.sim.apply(JointCommand(hold, np.zeros_like(hold)))
            self.sim.step(self.dt)
            self._tick_estimate(candidates)
            self._record()
            if float(np.abs(self.measurement.velocities[rows]).max(initial=0.0)) > self.settings.finger_speed_at_rest:
                moving_since = self.sim.time
            elif self.sim.time - moving_since > 0.05:
                break

    def _fail(self, segment: int | None, cause: FailureCause, message: str) -> None:
        """Stop safely: hold the measured joints at zero velocity, record the failure."""
        if self.log.failure is None:
            self.log.failure = Failure(segment, cause, message)
        if self.log.segments and segment is not None:
            self.log.segments[-1].t_end = self.sim.time
        try:
            measurement = self.sim.measure()
            hold = measurement.positions[self._commanded_rows]
            if np.all(np.isfinite(hold)):
                hold, _ = self.guard.apply(hold, np.zeros_like(hold))
                self.sim.apply(JointCommand(hold, np.zeros_like(hold)))
        except (SimulationBlowUp, UnsafeCommand):
            pass
