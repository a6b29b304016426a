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
* **collision**: every sample (junctions included) and the trajectory between successive
  samples (robot joints interpolated, objects following the leaf), every pair. Each pair's
  distance lower bound is carried along the samples with its relative-motion bound and
  re-evaluated only where it may have run out (:mod:`taskc.plan.check_collisions`); where
  bounds leave an interval between two samples open, coal at a resolution of ``fine_step``
  (default half the planner's ``validation_step``, in the same displacement-bound metric).
  ``tests/test_check_sweep.py`` compares with coal on every pair at every sample.
* **balance** (legged robots): the centre of mass over the support polygon at every sample
  and every configuration checked between samples (:func:`taskc.graph.balance.balance_violations`);
* **limits**: joint position limits, velocity limits, accelerations (finite
  differences of the sampled velocities), velocities consistent with positions;
* **continuity**: segments meet (same configuration, same time), junctions lie in
  the states of the segments they join, the plan starts at the spec's initial
  placements (or, for a plan with a recorded ``start``, at that configuration, in that
  state: a replan during a run) and ends at its goal.

Independence (docs/planning.md, "Checker speed", lists it in full): shared with the planner
are the definitions (constraints and their threshold test, the collision model, the sphere
model and its per-pair bounds, coal's pair bound, the leaves' motion bound matrix and which
pairs a leaf keeps rigid, ``Leaf.follow`` between samples). The checker's own: the path (the
stored timed samples, not the planner's nodes and pieces), the forward sweep over samples with
per-pair budgets (the planner certifies pieces by a breadth-first dichotomy), the
discretization at half the planner's step where bounds do not cover, the residual and drift
evaluation (:mod:`taskc.plan.check_leaf`, not the planner's ``Leaf.residual``), limits
recomputed from the spec.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from taskc.graph.balance import balance_violations
from taskc.graph.tolerances import exceeds, satisfied
from taskc.plan.artifact import Plan, PlanSegment, read_plan, resolve_spec
from taskc.plan.check_collisions import CollisionSweep, differences
from taskc.plan.check_leaf import LeafSamples
from taskc.plan.timing import CONSISTENCY_FLOOR, CONSISTENCY_SHARE
from taskc.plan.validation import grasp_key
from taskc.world.build import se3_from_pose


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
        """``progress(done, total, segment)`` is called after each segment with the samples checked
        so far and in all (for a progress bar)."""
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
        self.sweep = CollisionSweep(self.validator, self.threshold)
        #: pair bounds evaluated, and configurations at which pairs were bounded or tested
        self.pair_bounds = self.collision_checks = 0
        #: wall-clock seconds per part: samples on their leaf, limits, collisions (of which between
        #: samples)
        self.timing = {"leaf_s": 0.0, "limits_s": 0.0, "collision_s": 0.0, "between_s": 0.0}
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
        total, done = sum(len(segment.q) for segment in plan.segments), 0
        for segment in plan.segments:
            self._segment(segment, previous_end)
            previous_end = (segment.q[-1], segment.t_end, segment.target_state)
            done += len(segment.q)
            if self.progress is not None:
                self.progress(done, total, segment)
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
        start = time.perf_counter()
        samples = LeafSamples(self.world, self.context.data, constraints, qs[0], grasped)
        drifted = frozenset(k for k in range(len(qs)) if not self._sample(
            index, name, samples, grasped, float(times[k]), qs[k]))
        leaf_done = time.perf_counter()
        dq = differences(self.world.model, qs)
        self._limits(segment, dq)
        limits_done = time.perf_counter()
        self._collisions(segment, leaf, grasped, dq, drifted)
        self.timing["leaf_s"] += leaf_done - start
        self.timing["limits_s"] += limits_done - leaf_done
        self.timing["collision_s"] += time.perf_counter() - limits_done

    def _collisions(self, segment: PlanSegment, leaf, grasped: dict[str, str], dq: np.ndarray,
                    drifted: frozenset[int]) -> None:
        """Every sample and the motion between samples, with the pairs' bounds carried along the
        samples (:class:`~taskc.plan.check_collisions.CollisionSweep`); where bounds leave an
        interval uncovered, coal at points at most ``fine_step`` apart (:meth:`_check_between`)."""
        validator, index, times, qs = self.validator, segment.index, segment.times, segment.q
        names, pairs = validator.cm.geometryObjects, validator.cm.collisionPairs
        validator.use_leaf(grasped)
        result = self.sweep.run(qs, dq, validator.active_pairs(), grasp_key(grasped), drifted)
        self.pair_bounds += result.pair_bounds
        self.collision_checks += result.configurations
        for k in sorted(result.collisions):
            hit = ", ".join(f"{names[pairs[p].first].name} / {names[pairs[p].second].name}"
                            for p in sorted(set(result.collisions[k])))
            self.add("collision", index, float(times[k]), f"in collision: {hit}")
        for k in sorted(result.between):
            pairs_k = sorted(set(result.between[k]))
            start = time.perf_counter()
            self._check_between(leaf, qs[k], qs[k + 1], pairs_k, index, float(times[k]))
            self.timing["between_s"] += time.perf_counter() - start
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

    def _sample(self, index, name, samples: LeafSamples, grasped, t: float, q: np.ndarray) -> bool:
        """One sample: on the leaf, objects where the leaf keeps them, balanced. False when an
        object drifted off the leaf."""
        self.samples += 1
        residual, drifts = samples.evaluate(q)
        if not satisfied(residual, self.threshold):
            self.add("constraint", index, t, f"constraints of `{name}` violated (error "
                     f"{exceeds(residual, self.threshold)})")
        on_leaf = True
        for obj, drift in drifts.items():  # pose in the gripper (grasped) or world, vs at q0
            if not satisfied(drift, self.threshold):
                on_leaf = False
                what = f"moved in its gripper `{grasped[obj]}`" if obj in grasped else "moved while not grasped"
                self.add("leaf", index, t, f"object `{obj}` {what} by {exceeds(drift, self.threshold)}")
        for message in balance_violations(self.graph, q):  # legged robots: CoM over the support polygon
            self.add("balance", index, t, message)
        return on_leaf

    def _limits(self, segment: PlanSegment, dq: np.ndarray) -> None:
        """Every sample within position and velocity limits; from each sample to the next,
        accelerations within limits and velocities consistent with positions (``dq``: the
        successive differences of the samples)."""
        model, index, times = self.world.model, segment.index, segment.times
        qs, vs = segment.q, segment.v
        limited_q = self.world.limited
        low = model.lowerPositionLimit[limited_q] - 1e-9
        high = model.upperPositionLimit[limited_q] + 1e-9
        outside = np.any((qs[:, limited_q] < low) | (qs[:, limited_q] > high), axis=1)
        for k in np.flatnonzero(outside).tolist():
            self.add("joint-limit", index, float(times[k]),
                     "configuration outside the joint limits")
        for k, i in self._first_over(np.abs(vs), self.vmax * (1 + 1e-6) + 1e-9):
            self.add("velocity", index, float(times[k]),
                     f"{self.plan.v_names[i]}: |v| {abs(vs[k, i]):.4g} > {self.vmax[i]:.4g}")
        if len(qs) < 2:
            return
        dt = np.diff(times)[:, None]
        acc = np.diff(vs, axis=0) / dt
        for k, i in self._first_over(np.abs(acc), self.amax * (1 + 1e-3) + 1e-6):
            self.add("acceleration", index, float(times[k]), f"{self.plan.v_names[i]}: "
                     f"|a| {abs(acc[k, i]):.4g} > {self.amax[i]:.4g}")
        limited = np.isfinite(self.amax)
        mismatch = np.abs(dq / dt - 0.5 * (vs[:-1] + vs[1:]))[:, limited]
        tolerance = CONSISTENCY_SHARE * self.vmax[limited] + CONSISTENCY_FLOOR
        for k in np.flatnonzero(np.any(mismatch > tolerance, axis=1)).tolist():
            self.add("velocity", index, float(times[k]), "velocities inconsistent with positions "
                     f"(mismatch {float(mismatch[k].max()):.3g} rad/s)")

    @staticmethod
    def _first_over(values: np.ndarray, limit: np.ndarray) -> list[tuple[int, int]]:
        """(row, first column over ``limit``) of each row of ``values`` with a value over it."""
        over = values > limit
        rows = np.flatnonzero(over.any(axis=1))
        return [(int(k), int(np.flatnonzero(over[k])[0])) for k in rows]

    def _check_between(self, leaf, qa, qb, pairs: list[int], index, t) -> None:
        """coal on ``pairs`` at points at most ``fine_step`` apart strictly between two samples.

        A pair whose bound at a point exceeds its bodies' relative motion to the next points (the
        interval's relative-motion bound, per point) is proven free there and not tested again
        until then; a point where no pair needs a test is not computed (unless balance needs it).
        """
        validator = self.validator
        distance = validator.metric.distance(qa, qb)
        n = math.ceil(distance / self.fine_step)
        per_point = validator.relative_motion(qa, qb, np.asarray(pairs, dtype=int)) / max(n, 1)
        covered = np.zeros(len(pairs), dtype=int)  # each pair is proven free up to this point
        legged = bool(self.world.bases)
        for j in range(1, n):
            due = np.flatnonzero(covered < j)
            if not len(due) and not legged:
                continue
            q = leaf.follow(pin.interpolate(self.world.model, qa, qb, j / n))
            for message in balance_violations(self.graph, q):
                self.add("balance", index, t, f"between samples: {message}")
            if not len(due):
                continue
            self.collision_checks += 1
            tested = [pairs[i] for i in due.tolist()]
            bounds = validator.coal_bounds(q, tested)
            hit = [p for p, b in zip(tested, bounds, strict=True) if b is None]
            if hit:
                names = self.validator.cm.geometryObjects
                found = [self.validator.cm.collisionPairs[p] for p in hit]
                text = ", ".join(f"{names[c.first].name} / {names[c.second].name}" for c in found)
                self.add("collision", index, t, f"in collision between samples: {text}")
                return
            reach = np.array(bounds) / np.maximum(per_point.take(due), 1e-300)
            covered[due] = j + np.maximum(np.ceil(np.minimum(reach, n)) - 1, 0).astype(int)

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
        for robot, pose in goal.base_poses.items():  # a floating base's part of a whole-body goal
            error = pin.log6(se3_from_pose(pose).actInv(pin.XYZQUATToSE3(last[world.bases[robot].q_slice])))
            if np.linalg.norm(error.vector) > 1e-6:
                self.add("goal", end_index, end_t, f"robot `{robot}` base ends {np.linalg.norm(error.linear):.4g} m"
                         f" / {np.linalg.norm(error.angular):.4g} rad from its goal pose")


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
            "collision_checks": checker.collision_checks, "pair_bounds": checker.pair_bounds,
            "pairs": len(world.collision_model.collisionPairs), "fine_step": checker.fine_step}
    return violations, info
