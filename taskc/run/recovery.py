"""Recovery (issue 14): after a recoverable failure, replan from the estimated state and go on.

When the supervisor stops on a recoverable failure (:data:`RECOVERABLE`: an object dropped, a
gripper closed on nothing, a segment's error beyond its bound, a segment's entry check), each
attempt ``n = 1, 2, ...`` (at most ``controller.recovery.attempts``):

1. **stops safely**: the gripper that lost its object (or closed on nothing) opens and the object
   is released in the estimator; after a drop the arm brakes to rest in ``BRAKE_S`` while lifting
   the gripper ``LIFT_M`` (stopping dead, the fingers strike the object still moving between
   them and tip it over: seen on half the seeds), otherwise it holds its measured joints;
2. **estimates**: the robot holds still ``SETTLE_S`` (the dropped object comes to rest), then up
   to ``DETECTION_WAIT_S`` more for a detection of every object concerned (the estimator's
   ``q_measured``: robot from the encoders, objects from vision). When one is not seen (a wrist
   camera centimetres above it sees its tag cut by the image border) the arm backs off until its
   camera looks at where the object was lost from ``LOOK_DISTANCE_M`` away
   (:func:`taskc.run.recovery_motions.look_at`),
   and looks again as long. An object no
   camera sees then is unrecoverable (``vision_lost``);
3. **projects** ``q_measured`` on the closest state of the *whole* graph (the estimator's
   projection with every state as candidate: the state whose Newton projection of ``q_measured``
   is nearest in ``|q ⊖ q_measured|``). The state must grasp nothing (a replan starts with the
   objects on surfaces) and lie within ``MAX_PROJECTION_DISTANCE`` of the measurement, else the
   object lies off every placement (e.g. on a face that is no contact surface): unrecoverable;
4. **replans** from that configuration and state to the spec's goal
   (:func:`taskc.plan.planner.plan_world` with ``start``; seed ``run seed * 1000 + n``, budget
   ``controller.recovery.timeout_s``; nothing found: ``planning_failed``), writes the plan,
   compiles and loads its bundle (``<work dir>/attempt-<n>/``);
5. **runs** it: a new :class:`~taskc.run.supervisor.Supervisor` over the new bundle, on the
   same simulation, vision and estimator. Faults tied to the first plan's segments (drops,
   slips, a dropout window of a segment) are not injected again.

The simulation does not advance while planning (a real robot would hold still as long).
Each attempt's logs accumulate into one :class:`~taskc.run.supervisor.RunLog` (plots and the
animation cover every attempt); the report lists the attempts.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from taskc.run import recovery_motions as motions
from taskc.run.report import FailureCause
from taskc.run.sim import JointCommand
from taskc.run.supervisor import Failure, RunLog, Supervisor

#: Failures after which the run can go on from where it is.
RECOVERABLE = frozenset({FailureCause.OBJECT_DROPPED, FailureCause.OBJECT_LEFT_BEHIND,
                         FailureCause.ERROR_BEYOND_BOUND, FailureCause.ENTRY_CHECK_FAILED})
SETTLE_S = 0.3
DETECTION_WAIT_S = 1.0
#: When an object drops: the arm brakes (joint velocities to zero, linearly, in this time, s) and
#: lifts its gripper (m) at once, so that the fingers do not strike the falling object.
BRAKE_S = 0.3
LIFT_M = 0.08
#: When a lost object is not seen: its arm's camera backs off to look at where it was lost from
#: this distance (m), in this time (s), and looks again.
LOOK_DISTANCE_M = 0.25
BACK_OFF_S = 1.5
#: Largest |q ⊖ q_measured| accepted for the projection on the start state (m and rad mixed).
MAX_PROJECTION_DISTANCE = 0.05


class Unrecoverable(Exception):
    """An attempt that cannot replan: its cause and why."""

    def __init__(self, cause: FailureCause, message: str):
        super().__init__(message)
        self.cause, self.message = cause, message


@dataclass
class Attempt:
    """One recovery attempt: what triggered it, what was estimated and planned, how it ended."""

    index: int
    cause: FailureCause
    failed_segment: int | None
    t_start: float
    seed: int
    estimated_state: str | None = None
    planning_time_s: float | None = None
    log: RunLog | None = None
    #: how the attempt ended (None: its bundle ran to the end)
    failure: Failure | None = None

    @property
    def outcome(self) -> str:
        if self.log is None:
            return "unrecoverable"
        return "succeeded" if self.failure is None else "failed"


@dataclass
class RecoveryContext:
    """What an attempt runs with: the run's world, graph, simulation, vision and settings."""

    world: object
    graph: object
    sim: object
    vision: Callable[[float], list]
    use_vision: bool
    seed: int
    attempts: int
    timeout_s: float
    work_dir: Path
    supervisor_kwargs: dict = field(default_factory=dict)


def recoverable(failure: Failure | None) -> bool:
    """A failure inside a segment whose cause allows replanning."""
    return failure is not None and failure.segment is not None and failure.cause in RECOVERABLE


def recover(context: RecoveryContext, supervisor: Supervisor) -> list[Attempt]:
    """Attempts after ``supervisor``'s failure, until one runs to the end or none is left."""
    attempts: list[Attempt] = []
    current = supervisor
    failure = supervisor.log.failure
    while recoverable(failure) and len(attempts) < context.attempts:
        n = len(attempts) + 1
        attempt = Attempt(n, failure.cause, failure.segment, context.sim.time, context.seed * 1000 + n)
        attempts.append(attempt)
        try:
            q, state = estimate_after_failure(context, current, failure)
            attempt.estimated_state = state
            bundle = _replan(context, q, state, attempt)
        except Unrecoverable as error:
            attempt.failure = Failure(None, error.cause, error.message)
            break
        current = Supervisor(context.world, context.graph, bundle, context.sim, context.vision,
                             use_vision=context.use_vision, estimator=current.estimator,
                             **context.supervisor_kwargs)
        attempt.log = current.run()
        failure = attempt.failure = attempt.log.failure
    return attempts


def estimate_after_failure(context: RecoveryContext, supervisor: Supervisor, failure: Failure) -> tuple:
    """Stop, release what was lost, wait for detections, project on the closest graph state.

    Returns ``(q, state)``: the projected configuration and its state (which grasps nothing).
    """
    from taskc.plan.path import grasped_objects

    world, graph, estimator = context.world, context.graph, supervisor.estimator
    segment = supervisor.bundle.segments[failure.segment]
    lost_at = {o: world.object_pose(estimator.q_measured, o).translation.copy() for o in supervisor.held}
    wanted = _release_lost(supervisor, failure, segment)
    if failure.cause == FailureCause.OBJECT_DROPPED and segment.roles.held_at_start:
        motions.brake_and_lift(_arm(context, supervisor), segment.roles.held_at_start[0][0], LIFT_M, BRAKE_S)
    if segment.roles.object is not None:
        wanted.add(segment.roles.object)
    holding = sorted(set(supervisor.held) - wanted)
    if holding:
        raise Unrecoverable(failure.cause, f"`{holding[0]}` is still held: recovery replans from objects "
                            "lying on surfaces only")
    _hold_still(context, supervisor, SETTLE_S)
    if context.use_vision:
        unseen = _wait_for_detections(context, supervisor, wanted)
        gripper = segment.roles.gripper or next((g for g, _ in segment.roles.held_at_start), None)
        lost = sorted(unseen & set(lost_at))
        if lost and gripper is not None and motions.look_at(_arm(context, supervisor), gripper,
                                                            lost_at[lost[0]], LOOK_DISTANCE_M, BACK_OFF_S):
            unseen = _wait_for_detections(context, supervisor, unseen)
        if unseen:
            raise Unrecoverable(FailureCause.VISION_LOST, f"`{sorted(unseen)[0]}` seen by no camera for "
                                f"{DETECTION_WAIT_S:g} s after the failure: its pose is unknown")
    elif wanted:
        raise Unrecoverable(failure.cause, f"without vision (--no-vs) the pose of `{sorted(wanted)[0]}` "
                            "after the failure is unknown")
    measurement = context.sim.measure()
    estimate = estimator.update(context.sim.time, measurement.positions, [], list(graph.states), project=True)
    grasped = grasped_objects(world, graph.states[estimate.state])
    if grasped:
        raise Unrecoverable(failure.cause, f"the estimated state `{estimate.state}` grasps "
                            f"{', '.join(sorted(grasped))}: recovery replans from placements only")
    if estimate.distance > MAX_PROJECTION_DISTANCE:
        raise Unrecoverable(failure.cause, f"the measured configuration is {estimate.distance:.3g} from its "
                            f"closest state `{estimate.state}`: an object lies off every placement")
    q = estimate.q.copy()
    for index, value in world.locked_q.items():
        q[index] = value
    return q, estimate.state


def _release_lost(supervisor: Supervisor, failure: Failure, segment) -> set[str]:
    """Open the grippers that lost their object (or closed on nothing); the objects they held."""
    if failure.cause not in (FailureCause.OBJECT_DROPPED, FailureCause.OBJECT_LEFT_BEHIND):
        return set()
    grippers = set(supervisor.held.values())
    if failure.cause == FailureCause.OBJECT_LEFT_BEHIND and segment.roles.gripper is not None:
        grippers.add(segment.roles.gripper)
    lost = set()
    for obj, gripper in list(supervisor.held.items()):
        if gripper in grippers:
            lost.add(obj)
            del supervisor.held[obj]
            supervisor.estimator.released(obj)
    for gripper in sorted(grippers):
        if supervisor.sim.attached(gripper):
            supervisor.sim.detach(gripper)
        supervisor.sim.command_gripper(gripper, "open")
    return lost


def _arm(context: RecoveryContext, supervisor: Supervisor) -> motions.ArmMotion:
    """The run's arms, moved through the supervisor's guard, estimating and recording each tick."""

    def tick(t: float) -> None:
        observations = context.vision(t) if context.use_vision else []
        supervisor.estimator.update(t, context.sim.measure().positions, observations, [])
        supervisor.record()

    return motions.ArmMotion(context.world, context.sim, supervisor.guard, supervisor.dt,
                             supervisor.estimator.q_measured, tick)


def _hold_still(context: RecoveryContext, supervisor: Supervisor, duration_s: float,
                until: Callable[[object], bool] | None = None) -> None:
    """Hold the measured joints for ``duration_s``, estimating (no projection) and recording,
    or less when ``until(estimate)`` holds."""
    sim, estimator = context.sim, supervisor.estimator
    rows = np.array([sim.joint_names.index(n) for n in sim.commanded_joints], dtype=int)
    hold, _ = supervisor.guard.apply(sim.measure().positions[rows], np.zeros(len(rows)))
    end = sim.time + duration_s
    while sim.time < end:
        sim.apply(JointCommand(hold, np.zeros_like(hold)))
        sim.step(supervisor.dt)
        observations = context.vision(sim.time) if context.use_vision else []
        estimate = estimator.update(sim.time, sim.measure().positions, observations, [])
        supervisor.record()
        if until is not None and until(estimate):
            return


def _wait_for_detections(context: RecoveryContext, supervisor: Supervisor, wanted: set[str]) -> set[str]:
    """Hold still until every object of ``wanted`` is detected, at most ``DETECTION_WAIT_S``;
    returns those never seen."""
    missing = set(wanted)

    def all_seen(estimate) -> bool:
        missing.difference_update(estimate.seen)
        return not missing

    if missing:
        _hold_still(context, supervisor, DETECTION_WAIT_S, all_seen)
    return missing


def _replan(context: RecoveryContext, q: np.ndarray, state: str, attempt: Attempt):
    """Plan from ``(q, state)`` to the goal, write and compile the plan, load its bundle."""
    from taskc.control import compile_bundle, write_bundle
    from taskc.control.bundle import load_bundle
    from taskc.errors import PlanningError
    from taskc.plan.artifact import write_plan
    from taskc.plan.planner import plan_world

    directory = context.work_dir / f"attempt-{attempt.index}"
    directory.mkdir(parents=True, exist_ok=True)
    plan_path = directory / "plan.json"
    started = time.perf_counter()
    try:
        outcome = plan_world(context.world, context.graph, context.world.spec_path, plan_path, attempt.seed,
                             context.timeout_s, start=(q, state))
    except PlanningError as error:
        attempt.planning_time_s = time.perf_counter() - started
        raise Unrecoverable(FailureCause.PLANNING_FAILED, f"replanning from `{state}`: {error}") from None
    attempt.planning_time_s = time.perf_counter() - started
    if not outcome.success:
        raise Unrecoverable(FailureCause.PLANNING_FAILED,
                            f"replanning from `{state}` found no path ({outcome.result.message})")
    write_plan(plan_path, outcome.plan, outcome.timing)
    compiled = compile_bundle(outcome.plan, context.graph, world=context.world)
    return load_bundle(write_bundle(compiled, directory / "bundle"))


def merged_log(first: RunLog, attempts: list[Attempt]) -> RunLog:
    """One log over the first run and every attempt (plots, animation); the last failure stands."""
    log = RunLog(segments=list(first.segments), failure=first.failure, tick_wall_s=list(first.tick_wall_s),
                 trajectory=list(first.trajectory), tracking_error=list(first.tracking_error),
                 guard=first.guard, commands=first.commands)
    for attempt in attempts:
        log.failure = attempt.failure
        if attempt.log is None:
            continue
        log.segments += attempt.log.segments
        log.tick_wall_s += attempt.log.tick_wall_s
        log.trajectory += attempt.log.trajectory
        log.tracking_error += attempt.log.tracking_error
        log.commands += attempt.log.commands
    return log
