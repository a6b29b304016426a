"""Planner end to end on the built-in pick-and-place: plan, check, determinism, corruption, artifacts."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from taskc.errors import ArtifactError
from taskc.plan.artifact import Plan, read_plan, write_plan
from taskc.plan.check import PlanChecker
from taskc.plan.planner import plan_world
from taskc.plan.timing import Profile, joint_limits
from taskc.plan.trajectory import must_stop

SPEC = Path(__file__).resolve().parents[1] / "specs" / "panda_pick_place.yaml"


@pytest.fixture(scope="module")
def world_graph():
    from taskc.graph import build_graph
    from taskc.world import build_world

    world = build_world(SPEC)
    return world, build_graph(world)


@pytest.fixture(scope="module")
def planned(world_graph, tmp_path_factory):
    world, graph = world_graph
    out = tmp_path_factory.mktemp("plan") / "plan.json"
    outcome = plan_world(world, graph, SPEC, out, seed=3, timeout_s=60)
    assert outcome.success, outcome.result.message
    write_plan(out, outcome.plan, outcome.timing)
    return out, outcome


def _check(world_graph, plan):
    world, graph = world_graph
    return PlanChecker(world, graph, plan).run()


def test_plan_passes_check_and_reaches_goal(world_graph, planned):
    path, _ = planned
    plan = read_plan(path)
    kinds = [s.kind for s in plan.segments]
    assert "grasp" in kinds and "lift" in kinds and "put" in kinds and "release" in kinds
    assert kinds.index("grasp") < kinds.index("lift") < kinds.index("put") < kinds.index("release")
    assert _check(world_graph, plan) == []
    world, _ = world_graph
    last = plan.segments[-1].q[-1]
    cube = world.objects["cube"].q_slice
    assert np.allclose(last[cube][:2], [0.45, 0.15], atol=1e-3)


def test_same_seed_same_bytes(world_graph, planned, tmp_path):
    path, _ = planned
    world, graph = world_graph
    again = tmp_path / "plan.json"
    # same directory depth matters only for the spec's relative path: compare with the path rewritten
    outcome = plan_world(world, graph, SPEC, path.parent / "again.json", seed=3, timeout_s=60)
    write_plan(again, outcome.plan)
    assert again.read_bytes() == path.read_bytes()


def test_check_detects_moved_object(world_graph, planned):
    path, _ = planned
    world, _ = world_graph
    document = json.loads(path.read_text())
    segment = next(s for s in document["segments"] if s["kind"] == "grasp")  # cube not grasped, must not move
    k = len(segment["q"]) // 2
    segment["q"][k][world.objects["cube"].q_slice.start] += 0.01
    kinds = {v.kind for v in _check(world_graph, Plan.model_validate(document))}
    assert "leaf" in kinds


def test_check_detects_collision(world_graph, planned):
    path, _ = planned
    world, _ = world_graph
    document = json.loads(path.read_text())
    segment = document["segments"][0]
    k = len(segment["q"]) // 2
    q = np.array(segment["q"][k])
    q[:7] = [0.0, 1.2, 0.0, -1.0, 0.0, 1.5, 0.8]  # arm leaning forward: the hand goes through the table
    segment["q"][k] = q.tolist()
    assert not world.is_collision_free(q)
    kinds = {v.kind for v in _check(world_graph, Plan.model_validate(document))}
    assert "collision" in kinds


def test_check_detects_speeding(world_graph, planned):
    path, _ = planned
    document = json.loads(path.read_text())
    segment = document["segments"][0]
    segment["times"] = [t * 0.5 for t in segment["times"]]
    kinds = {v.kind for v in _check(world_graph, Plan.model_validate(document))}
    assert kinds & {"velocity", "acceleration", "continuity"}


def test_timing_respects_limits(world_graph, planned):
    world, _ = world_graph
    _, outcome = planned
    vmax, amax = joint_limits(world)
    limited = np.isfinite(vmax)
    segments = outcome.plan.segments
    for k, segment in enumerate(segments):
        times, vs = segment.times, segment.v
        assert np.all(np.abs(vs[:, limited]) <= vmax[limited] * (1 + 1e-9))
        acc = np.diff(vs[:, limited], axis=0) / np.diff(times)[:, None]
        assert np.all(np.abs(acc) <= amax[limited] * (1 + 1e-6))
        # at rest where the motion must stop (a gripper action, a contact change) and at both ends
        if k == 0 or must_stop(segments[k - 1].kind, segment.kind):
            assert np.all(np.abs(vs[0]) < 1e-12)
        if k == len(segments) - 1 or must_stop(segment.kind, segments[k + 1].kind):
            assert np.all(np.abs(vs[-1]) < 1e-12)
        assert np.all(np.diff(times) <= 0.01 + 1e-9)


def test_profile_is_time_optimal_trapezoid():
    p = Profile(2.0, 4.0)  # V^2/A = 1: exactly triangular
    assert p.duration == pytest.approx(1.0)
    s, sdot = p.at(p.duration / 2)
    assert s == pytest.approx(0.5) and sdot == pytest.approx(2.0)
    p = Profile(1.0, 10.0)
    assert p.duration == pytest.approx(1.0 + 0.1)
    assert p.at(p.duration)[0] == 1.0


def test_artifact_refusals(planned, tmp_path):
    path, _ = planned
    text = path.read_text()
    truncated = tmp_path / "truncated.json"
    truncated.write_text(text[: len(text) // 2])
    with pytest.raises(ArtifactError, match="truncated"):
        read_plan(truncated)
    foreign = tmp_path / "foreign.json"
    foreign.write_text(json.dumps({"format": "taskc-bundle", "version": 1}))
    with pytest.raises(ArtifactError, match="not a taskc plan"):
        read_plan(foreign)
    other = tmp_path / "other.json"
    plan = json.loads(text)
    plan["version"] = 2
    other.write_text(json.dumps(plan))
    with pytest.raises(ArtifactError, match="version"):
        read_plan(other)
    rows = tmp_path / "rows.json"
    plan["version"] = 1
    plan["segments"][0]["q"].pop()
    rows.write_text(json.dumps(plan))
    with pytest.raises(ArtifactError, match=r"rows.json: malformed plan file: `segments\[0\]`: \d+ times, "
                                            r"\d+ q rows and \d+ v rows"):
        read_plan(rows)


def test_non_finite_numbers_refused_with_their_position(planned, tmp_path):
    from pydantic import ValidationError

    path, outcome = planned
    plan = json.loads(path.read_text())
    plan["segments"][1]["q"][2][0] = float("nan")
    corrupted = tmp_path / "nan.json"
    corrupted.write_text(json.dumps(plan))  # Python writes NaN literally, taskc never does
    with pytest.raises(ArtifactError, match=r"nan\.json:1:\d+: non-finite number `NaN`"):
        read_plan(corrupted)
    in_memory = outcome.plan.model_dump()
    in_memory["segments"][0]["q"][1][3] = float("inf")
    with pytest.raises(ValidationError, match="NaN or an infinity") as error:  # a Plan cannot hold one
        Plan.model_validate(in_memory)
    assert [e["loc"] for e in error.value.errors()] == [("segments", 0, "q")]


def test_plan_matches_schema(planned):
    import jsonschema

    path, _ = planned
    schema = json.loads((SPEC.parents[1] / "schemas" / "taskc-plan.schema.json").read_text())
    jsonschema.validate(json.loads(path.read_text()), schema)
