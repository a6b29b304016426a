"""Independent re-validation of a plan file (``taskc check plan.json``).

Rebuilds the world and the graph from the plan's spec (its sha256 and the graph
hash must match) and checks, on the samples of every segment:

* **constraints**: the segment's transition's path constraints, and its leaf
  constraints with the right-hand side of the segment's first sample, hold
  (error below the spec's ``error_threshold``, 1e-4 by default: the planner's own test,
  :func:`taskc.graph.tolerances.satisfied`);
* **leaf**: objects not grasped in the transition's containing state do not move;
  grasped objects keep their pose in their gripper (same threshold, on the
  SE(3) log of the drift);
* **collision**: every sample (junctions included) with every pair; between successive
  samples the trajectory (robot joints interpolated, objects following the leaf) at a
  resolution of ``fine_step`` (default half the planner's ``validation_step``, in the same
  displacement-bound metric), with the pairs whose relative pose the leaf can change.
  Each configuration is tested with the planner's broad phase (sphere lower bounds prove
  most pairs apart, coal decides the rest: the same answer as coal on every pair, which
  ``tests/test_stages_agree.py`` verifies), at half the step.
* **balance** (legged robots): the centre of mass over the support polygon at every sample
  and every configuration checked between samples (:func:`taskc.graph.balance.balance_violations`);
* **limits**: joint position limits, velocity limits, accelerations (finite
  differences of the sampled velocities), velocities consistent with positions;
* **continuity**: segments meet (same configuration, same time), junctions lie in
  the states of the segments they join, the plan starts at the spec's initial
  placements (or, for a plan with a recorded ``start``, at that configuration, in that
  state: a replan during a run) and ends at its goal.

Independence: what it shares with the planner are the definitions (constraints, the
residual and its threshold, the collision model and its sphere bounds, coal); the path it
verifies is its own: the stored samples (not the planner's nodes and projected points), a
discretization at half the planner's step (not the planner's continuous certification),
the leaf rebuilt from each segment's first sample, limits recomputed from the spec.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from taskc.graph.balance import balance_violations
from taskc.graph.tolerances import exceeds, satisfied
from taskc.plan.artifact import Plan, PlanSegment, read_plan, resolve_spec
from taskc.plan.timing import CONSISTENCY_FLOOR, CONSISTENCY_SHARE


@dataclass
class Violation:
    kind: str
    segment: int | None
    t: float | None
    message: str

    def to_json(self) -> dict:
        return {"kind": self.kind, "segment": self.segment, "t": self.t, "message": self.message}

    def format(self) -> str:
        where = "" if self.segment is None else f"segment {self.segment}"
        if self.t is not None:
            where += f" at t={self.t:.3f}s"
        return f"{self.kind}: {where + ': ' if where else ''}{self.message}"


class PlanChecker:
    def __init__(self, world, graph, plan: Plan, fine_step: float | None = None, max_violations: int = 50,
                 progress=None):
        """``progress(done, total, segment)`` is called after each segment (for a progress bar)."""
        from taskc.plan.context import PlanningContext
        from taskc.plan.path import Leaf, grasped_objects
        from taskc.plan.timing import joint_limits
        from taskc.plan.validation import PathValidator

        self.world, self.graph, self.plan = world, graph, plan
        settings = world.spec.planner
        self.threshold = settings.error_threshold
        self.fine_step = fine_step or settings.validation_step / 2
        self.context = PlanningContext(world)
        self.validator = PathValidator(self.context, self.fine_step)
        self.vmax, self.amax = joint_limits(world)
        self.violations: list[Violation] = []
        self.max_violations = max_violations
        self._Leaf, self._grasped = Leaf, grasped_objects
        self.samples = 0
        self.progress = progress

    def add(self, kind, segment, t, message) -> None:
        if len(self.violations) < self.max_violations:
            self.violations.append(Violation(kind, segment, t, message))

    def run(self) -> list[Violation]:
        plan, world, graph = self.plan, self.world, self.graph
        if plan.graph_hash != graph.hash:
            self.add("graph", None, None, f"the plan was made on graph {plan.graph_hash[:12]}, the spec now gives "
                     f"{graph.hash[:12]}: re-run `taskc plan`")
            return self.violations
        if list(plan.q_names) != list(world.q_names):
            self.add("layout", None, None, "configuration layout differs from the spec's world")
            return self.violations
        previous_end = None
        for done, segment in enumerate(plan.segments, 1):
            self._segment(segment, previous_end)
            previous_end = (segment.q[-1], segment.t_end, segment.target_state)
            if self.progress is not None:
                self.progress(done, len(plan.segments), segment)
        self._ends()
        return self.violations

    # ---------------------------------------------------------------- per segment

    def _segment(self, segment: PlanSegment, previous_end) -> None:
        """Every check of one segment: junction, end collisions, each sample, each interval."""
        index, name = segment.index, segment.transition
        if name not in self.graph.transitions:
            self.add("transition", index, None, f"unknown transition `{name}`")
            return
        transition = self.graph.transitions[name]
        times, qs = segment.times, segment.q
        if np.any(np.diff(times) <= 0):
            self.add("time", index, None, "sample times are not increasing")
            return
        if previous_end is not None:
            self._junction(index, transition, times[0], qs[0], previous_end)
        grasped = self._grasped(self.world, self.graph.states[transition.containing_state])
        constraints = transition.constraints_with_rhs(transition.leaf_of(qs[0]))
        leaf = self._Leaf(self.context, transition, qs[0], grasped, self.threshold, constraints=constraints)
        for k in range(len(qs)):
            self._sample(index, name, leaf, grasped, float(times[k]), qs[k], segment.v[k])
        for k in range(len(qs) - 1):
            self._interval(index, segment, k)
        self._collisions(segment, leaf, grasped)

    def _collisions(self, segment: PlanSegment, leaf, grasped: dict[str, str]) -> None:
        """Every sample against every pair; between samples, the pairs the leaf can change.

        At each sample, distance lower bounds of every pair (None: a pair collides). Between
        two samples, a pair whose bodies move relative to each other by less than the sum of
        its two bounds is free all along (continuously); each other pair is tested with coal
        at points at most ``fine_step`` apart (:meth:`_check_between`).
        """
        validator, index, times, qs = self.validator, segment.index, segment.times, segment.q
        every = np.arange(len(validator.cm.collisionPairs))
        validator.use_leaf(grasped)
        active = validator.active_pairs()
        bounds = []
        for k in range(len(qs)):
            lb = validator.pair_lower_bounds(qs[k], every)
            if lb is None:
                pairs = ", ".join(f"{a} / {b}" for a, b in validator.colliding_pairs(qs[k]))
                self.add("collision", index, float(times[k]), f"in collision: {pairs}")
            bounds.append(None if lb is None else lb.take(active))
        for k in range(len(qs) - 1):
            if bounds[k] is None or bounds[k + 1] is None:
                uncertified = active.tolist()
            else:
                motion = validator.relative_motion(qs[k], qs[k + 1], active)
                uncertified = active[bounds[k] + bounds[k + 1] < motion].tolist()
            if uncertified:
                self._check_between(leaf, qs[k], qs[k + 1], uncertified, index, float(times[k]))
        validator.use_leaf(None)

    def _junction(self, index: int, transition, t0: float, q0: np.ndarray, previous_end) -> None:
        """The segment starts where and when the previous ended, in its state and in the transition's source."""
        q_end, t_end, state = previous_end
        if abs(t0 - t_end) > 1e-9:
            self.add("continuity", index, t0, f"starts at {t0:.6f}s, previous ended at {t_end:.6f}s")
        gap = float(np.linalg.norm(pin.difference(self.world.model, q_end, q0)))
        if gap > 1e-9:
            self.add("continuity", index, t0, f"starts {gap:.3g} away from where the previous segment ended")
        for s in (state, transition.source):
            residual = self.graph.states[s].residual(q0)
            if not satisfied(residual, self.threshold):
                self.add("junction", index, t0, f"junction not in state `{s}` (error "
                         f"{exceeds(residual, self.threshold)})")

    def _sample(self, index, name, leaf, grasped, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """One sample: on the leaf, objects where the leaf keeps them, within position and velocity limits."""
        world = self.world
        self.samples += 1
        residual = leaf.residual(q)
        if not satisfied(residual, self.threshold):
            self.add("constraint", index, t, f"constraints of `{name}` violated (error "
                     f"{exceeds(residual, self.threshold)})")
        for obj, drift in leaf.drifts(q).items():  # pose in the gripper (grasped) or world, vs at q0
            if not satisfied(drift, self.threshold):
                what = f"moved in its gripper `{grasped[obj]}`" if obj in grasped else "moved while not grasped"
                self.add("leaf", index, t, f"object `{obj}` {what} by {exceeds(drift, self.threshold)}")
        if not world.within_limits(q, 1e-9):
            self.add("joint-limit", index, t, "configuration outside the joint limits")
        for message in balance_violations(self.graph, q):  # legged robots: CoM over the support polygon
            self.add("balance", index, t, message)
        over = np.abs(v) > self.vmax * (1 + 1e-6) + 1e-9
        if over.any():
            i = int(np.flatnonzero(over)[0])
            self.add("velocity", index, t, f"{self.plan.v_names[i]}: |v| {abs(v[i]):.4g} > {self.vmax[i]:.4g}")

    def _interval(self, index: int, segment: PlanSegment, k: int) -> None:
        """From sample ``k`` to ``k + 1``: acceleration within limits, velocities consistent with positions."""
        times, qs, vs = segment.times, segment.q, segment.v
        limited = np.isfinite(self.amax)
        dt = times[k + 1] - times[k]
        acc = (vs[k + 1] - vs[k]) / dt
        over = np.abs(acc) > self.amax * (1 + 1e-3) + 1e-6
        if over.any():
            i = int(np.flatnonzero(over)[0])
            self.add("acceleration", index, float(times[k]), f"{self.plan.v_names[i]}: "
                     f"|a| {abs(acc[i]):.4g} > {self.amax[i]:.4g}")
        mean = pin.difference(self.world.model, qs[k], qs[k + 1]) / dt
        expected = 0.5 * (vs[k] + vs[k + 1])
        mismatch = np.abs(mean - expected)[limited]
        tolerance = CONSISTENCY_SHARE * self.vmax[limited] + CONSISTENCY_FLOOR
        if np.any(mismatch > tolerance):
            self.add("velocity", index, float(times[k]), "velocities inconsistent with positions "
                     f"(mismatch {float(mismatch.max()):.3g} rad/s)")

    def _check_between(self, leaf, qa, qb, pairs: list[int], index, t) -> None:
        """coal on ``pairs`` at points at most ``fine_step`` apart strictly between two samples."""
        distance = self.validator.metric.distance(qa, qb)
        n = math.ceil(distance / self.fine_step)
        for j in range(1, n):
            q = leaf.follow(pin.interpolate(self.world.model, qa, qb, j / n))
            for message in balance_violations(self.graph, q):
                self.add("balance", index, t, f"between samples: {message}")
            if self.validator.pairs_collide(q, pairs):
                names = ", ".join(f"{a} / {b}" for a, b in self.validator.last_collision_pairs)
                self.add("collision", index, t, f"in collision between samples: {names}")
                return

    # ---------------------------------------------------------------- start and end

    def _ends(self) -> None:
        plan, world = self.plan, self.world
        if not plan.segments:
            self.add("empty", None, None, "the plan has no segment")
            return
        goal = world.spec.task.goal
        first = plan.segments[0].q[0]
        last = plan.segments[-1].q[-1]
        end_index, end_t = len(plan.segments) - 1, plan.segments[-1].t_end
        self._start(first)
        for name, pose in world.goal_object_poses().items():
            error = pin.log6(pose.actInv(world.object_pose(last, name))).vector
            linear, angular = float(np.linalg.norm(error[:3])), float(np.linalg.norm(error[3:]))
            if linear > goal.position_tolerance or angular > goal.orientation_tolerance:
                self.add("goal", end_index, end_t,
                         f"object `{name}` ends {linear:.4g} m / {angular:.4g} rad "
                         "from its goal")
        for robot, joints in goal.robots.items():
            for joint, value in joints.items():
                if abs(last[world.joint_q_index(robot, joint)] - value) > 1e-6:
                    self.add("goal", end_index, end_t,
                             f"robot `{robot}` joint `{joint}` ends at {last[world.joint_q_index(robot, joint)]:.6g}, "
                             f"goal {value:.6g}")


    def _start(self, first: np.ndarray) -> None:
        """Objects start at the spec's initial placements, or at the plan's recorded start."""
        plan, world = self.plan, self.world
        tolerance = world.spec.task.goal.position_tolerance
        if plan.start is None:
            expected, what = world.initial_configuration(), "its initial placement"
        else:
            expected, what = plan.start.q, "the plan's recorded start"
            state = plan.start.state
            if state not in self.graph.states:
                self.add("start", 0, 0.0, f"the recorded start state `{state}` is not in the graph")
            else:
                if plan.segments[0].source_state != state:
                    self.add("start", 0, 0.0, f"the first segment leaves `{plan.segments[0].source_state}`, "
                             f"the recorded start state is `{state}`")
                residual = self.graph.states[state].residual(first)
                if residual >= self.threshold:
                    self.add("start", 0, 0.0, f"the first configuration is not in the start state `{state}` "
                             f"(error {residual:.3g})")
            gap = float(np.linalg.norm(pin.difference(world.model, expected, first)))
            if gap > tolerance:
                self.add("start", 0, 0.0, f"the first configuration is {gap:.3g} from the recorded start")
        for name, info in world.objects.items():
            error = pin.log6(pin.XYZQUATToSE3(expected[info.q_slice]).actInv(pin.XYZQUATToSE3(first[info.q_slice])))
            if np.linalg.norm(error.linear) > tolerance:
                self.add("start", 0, 0.0, f"object `{name}` does not start at {what}")


def check_plan(path: str | Path, fine_step: float | None = None, progress=None) -> tuple[list[Violation], dict]:
    """Check a plan file; returns (violations, info). ArtifactError if it cannot be read or matched."""
    from taskc.graph import build_graph
    from taskc.world import build_world

    plan = read_plan(path)
    spec_path = resolve_spec(plan, path)
    world = build_world(spec_path)
    graph = build_graph(world)
    checker = PlanChecker(world, graph, plan, fine_step, progress=progress)
    violations = checker.run()
    info = {"segments": len(plan.segments), "samples": checker.samples,
            "collision_checks": checker.validator.checks, "fine_step": checker.fine_step}
    return violations, info
