"""The detour pass (taskc.plan.detours): a put-and-lift cycle without letting go is removed before
the shortcut, no waypoint is skipped, and the plan still checks."""

from __future__ import annotations

from pathlib import Path

import pytest

from taskc.plan.detours import remove_detours
from taskc.plan.mrrt import ManipulationRRT

SPEC = Path(__file__).resolve().parents[1] / "specs" / "panda_pick_place.yaml"


@pytest.fixture(scope="module")
def solved():
    from taskc.graph import build_graph
    from taskc.world import build_world

    world = build_world(SPEC)
    graph = build_graph(world)
    planner = ManipulationRRT(world, graph, seed=0)
    result = planner.solve()
    assert result.success
    return world, graph, planner, result.pieces


def _kinds(graph, pieces) -> list[str]:
    return [graph.transitions[p.transition].kind for p in pieces]


def _with_put_and_lift_back(graph, pieces, times: int):
    """``pieces`` with the lift undone and redone ``times`` times right after it (the object put
    back where it was lifted from and lifted again, never released)."""
    k = _kinds(graph, pieces).index("lift")
    lift = pieces[k]
    lift_t = graph.transitions[lift.transition]
    put_t = next(t for t in graph.transitions.values()
                 if t.source == lift_t.target and t.target == lift_t.source and t.kind == "put")
    cycle = [lift.reversed(put_t.name), lift] * times
    return pieces[:k + 1] + cycle + pieces[k + 1:]


@pytest.mark.parametrize("times", [1, 12])
def test_put_and_lift_cycles_without_release_are_removed(solved, times):
    world, graph, planner, pieces = solved
    detoured = _with_put_and_lift_back(graph, pieces, times)
    assert _kinds(graph, detoured).count("put") == 1 + times
    cleaned, removed = remove_detours(planner, detoured)
    assert removed >= 1
    kinds = _kinds(graph, cleaned)
    assert kinds.count("put") == 1 and kinds.count("lift") == 1  # the needed vertical moves stay
    assert kinds.count("grasp") == 1 and kinds.count("release") == 1


def test_a_plan_with_a_cycle_removed_checks(solved, tmp_path):
    from taskc.plan.check import PlanChecker
    from taskc.plan.postprocess import finish_plan

    world, graph, planner, pieces = solved
    detoured = _with_put_and_lift_back(graph, pieces, 2)
    plan, metrics, _ = finish_plan(world, graph, planner, detoured, SPEC, tmp_path / "plan.json")
    assert metrics["detours_removed"] >= 1
    assert [s.kind for s in plan.segments].count("put") == 1
    assert PlanChecker(world, graph, plan).run() == []


def test_a_regrasp_that_returns_to_the_same_grasp_is_removed(solved):
    """Released, grasped again the same way, released again: one release is left."""
    world, graph, planner, pieces = solved
    k = _kinds(graph, pieces).index("release")
    release = pieces[k]
    release_t = graph.transitions[release.transition]
    grasp_t = next(t for t in graph.transitions.values()
                   if t.source == release_t.target and t.target == release_t.source and t.kind == "grasp")
    detoured = pieces[:k + 1] + [release.reversed(grasp_t.name), release] + pieces[k + 1:]
    cleaned, removed = remove_detours(planner, detoured)
    assert removed >= 1
    kinds = _kinds(graph, cleaned)
    assert kinds.count("grasp") == 1 and kinds.count("release") == 1
