"""Recovery (issue 14) on real PyBullet, PlaCo and the real planner: planning from a mid-task
configuration, the plan's recorded start and its check, the estimate after a drop, and a run
that picks a dropped cube up where it fell and finishes (oracle vision keeps it short)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from taskc.plan.artifact import dumps as plan_dumps
from taskc.plan.artifact import read_plan, write_plan
from taskc.plan.check import check_plan
from taskc.plan.path import grasped_objects
from taskc.run import recovery
from taskc.run.report import FailureCause, dumps, read_report
from taskc.run.runner import RunOptions, run_bundle

SPECS = Path(__file__).resolve().parent.parent / "specs"

DROP = "version: 1\nfaults:\n  - {type: drop, object: cube, segment: 3, at_fraction: 0.5}\n"


@pytest.fixture(scope="module")
def pick_place(real_plans):
    return real_plans["panda_pick_place"]


@pytest.fixture(scope="module")
def bundle(tmp_path_factory, pick_place):
    from taskc.control import compile_bundle, write_bundle

    world, graph, plan = pick_place
    return write_bundle(compile_bundle(plan, graph, world=world), tmp_path_factory.mktemp("rec") / "bundle")


@pytest.fixture(scope="module")
def drop_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("faults") / "drop.yaml"
    path.write_text(DROP)
    return path


def _mid_task(world, graph, tmp_path, seed: int = 1):
    """A plan from the cube placed 10 cm / 17 cm off its initial placement, turned 0.4 rad."""
    from taskc.plan.planner import plan_world

    q = world.initial_configuration()
    world.set_object_pose(q, "cube", pin.SE3(pin.rpy.rpyToMatrix(0, 0, 0.4), np.array([0.55, 0.02, 0.025])))
    path = tmp_path / "mid.plan.json"
    outcome = plan_world(world, graph, SPECS / "panda_pick_place.yaml", path, seed, 30.0, start=(q, "free"))
    assert outcome.success, outcome.result.message
    write_plan(path, outcome.plan)
    return q, path, outcome.plan


def test_a_plan_from_a_mid_task_configuration_records_its_start_checks_and_compiles(pick_place, tmp_path):
    from taskc.control import compile_bundle

    world, graph, plan = pick_place
    assert '"start"' not in plan_dumps(plan)  # a plan from the spec's placements writes no start
    q, path, mid = _mid_task(world, graph, tmp_path)
    assert mid.start is not None and mid.start.state == "free" == mid.segments[0].source_state
    first = mid.segments[0].q[0]
    assert np.allclose(first[world.objects["cube"].q_slice][:2], [0.55, 0.02], atol=1e-6)
    assert np.allclose(mid.start.q, first)
    assert plan_dumps(read_plan(path)) == plan_dumps(mid)
    violations, _ = check_plan(path)
    assert violations == [], [v.format() for v in violations]
    compiled = compile_bundle(path)
    assert [s.transition for s in compiled.manifest.segments] == [s.transition for s in mid.segments]


def test_the_check_compares_the_start_with_the_recorded_one(pick_place, tmp_path):
    world, graph, _ = pick_place
    _, path, mid = _mid_task(world, graph, tmp_path)
    moved = mid.start.q.copy()
    moved[world.objects["cube"].q_slice.start] += 0.05
    write_plan(path, mid.model_copy(update={"start": mid.start.model_copy(update={"q": moved})}))
    kinds = {v.kind for v in check_plan(path)[0]}
    assert kinds == {"start"}
    write_plan(path, mid.model_copy(update={"start": None}))  # then the spec's initial placement is expected
    messages = [v.message for v in check_plan(path)[0]]
    assert messages == ["object `cube` does not start at its initial placement"]


@pytest.fixture(scope="module")
def recovered(bundle, drop_file, tmp_path_factory):
    """The drop run with --recover (oracle vision, seed 0), and what the estimation gave each attempt:
    (q, state, true cube pose at that moment)."""
    estimates = []
    original = recovery.estimate_after_failure

    def spy(context, supervisor, failure):
        q, state = original(context, supervisor, failure)
        estimates.append((q, state, context.sim.object_poses()["cube"]))
        return q, state

    monkeypatch = pytest.MonkeyPatch()
    monkeypatch.setattr(recovery, "estimate_after_failure", spy)
    try:
        result = run_bundle(bundle, RunOptions(vision="oracle", faults_file=drop_file, recover=True),
                            tmp_path_factory.mktemp("recovered") / "run")
    finally:
        monkeypatch.undo()
    return result, estimates


def test_after_a_drop_the_estimate_is_the_cube_on_the_table_not_grasped(recovered, pick_place):
    world, graph, _ = pick_place
    _, estimates = recovered
    assert estimates
    for q, state, truth in estimates:
        assert grasped_objects(world, graph.states[state]) == {}
        assert graph.states[state].residual(q) < world.spec.planner.error_threshold
        estimated = world.object_pose(q, "cube")
        assert abs(estimated.translation[2] - 0.025) < 1e-3  # on the table top
        assert np.linalg.norm(estimated.translation - truth.translation) < 3e-3
        assert np.linalg.norm(pin.log3(estimated.rotation.T @ truth.rotation)) < np.radians(2)


def test_with_recovery_a_dropped_cube_is_picked_up_where_it_fell(recovered):
    result, _ = recovered
    report = result.report
    assert report.success, report.failure
    assert [s.ok for s in report.segments] == [True, True, True, False]
    attempt = report.attempts[-1]
    assert report.attempts[0].cause == FailureCause.OBJECT_DROPPED and report.attempts[0].failed_segment == 3
    assert attempt.outcome == "succeeded" and attempt.estimated_state == "free"
    assert attempt.seed == 1 and attempt.planning_time_s > 0
    assert attempt.segments and all(s.ok for s in attempt.segments)
    cube = next(o for o in report.objects if o.name == "cube")
    assert cube.position_error_m < 5e-3 and cube.angle_error_rad < np.radians(3)
    assert (result.directory / "recovery" / "attempt-1" / "plan.json").is_file()
    assert dumps(read_report(result.directory)) == dumps(report)
    assert "## Recovery" in (result.directory / "report.md").read_text()
    times = [t for t, _ in result.log.trajectory]  # the animation covers the first run and the attempt
    assert times[-1] >= attempt.segments[-1].t_start_s and np.all(np.diff(times) > 0)


def test_without_vision_a_dropped_cube_is_unrecoverable_and_without_recovery_no_attempts(bundle, drop_file,
                                                                                         tmp_path):
    blind = run_bundle(bundle, RunOptions(no_vs=True, faults_file=drop_file, recover=True), tmp_path / "b").report
    assert not blind.success and len(blind.attempts) == 1
    assert blind.attempts[0].outcome == "unrecoverable" and blind.attempts[0].planning_time_s is None
    assert blind.failure.cause == FailureCause.OBJECT_DROPPED and "without vision" in blind.failure.message
    plain = run_bundle(bundle, RunOptions(vision="oracle", faults_file=drop_file), tmp_path / "p").report
    assert plain.attempts is None and plain.failure.cause == FailureCause.OBJECT_DROPPED
    assert "attempts" not in json.loads((tmp_path / "p" / "report.json").read_text())
