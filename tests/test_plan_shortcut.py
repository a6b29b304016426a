"""Shortcut on the HPP reference scene: a useless place-and-regrasp is removed, plans still pass the checker."""

from __future__ import annotations

from pathlib import Path

import pytest

from taskc.plan.check import PlanChecker
from taskc.plan.mrrt import ManipulationRRT
from taskc.plan.planner import plan_world
from taskc.plan.shortcut import skip_detours

SPEC = Path(__file__).resolve().parents[1] / "specs" / "hpp_panda_box.yaml"
REGRASP_SEED = 24  # this seed's raw path puts the box down on the way and grasps it again


@pytest.fixture(scope="module")
def world_graph():
    from taskc.graph import build_graph
    from taskc.world import build_world

    world = build_world(SPEC)
    return world, build_graph(world)


def _grasps(graph, pieces):
    return sum(1 for p in pieces if graph.transitions[p.transition].kind == "grasp")


def test_skip_detours_removes_the_regrasp(world_graph):
    world, graph = world_graph
    planner = ManipulationRRT(world, graph, seed=REGRASP_SEED)
    result = planner.solve()
    assert result.success
    assert _grasps(graph, result.pieces) == 2
    pieces, skips = skip_detours(planner, result.pieces)
    assert skips >= 1 and _grasps(graph, pieces) == 1
    kinds = [graph.transitions[p.transition].kind for p in pieces]
    assert kinds.count("lift") == 1 and kinds.count("put") == 1  # the vertical moves are kept


def test_plan_after_shortcut_passes_check(world_graph, tmp_path):
    world, graph = world_graph
    outcome = plan_world(world, graph, SPEC, tmp_path / "plan.json", seed=REGRASP_SEED)
    assert outcome.success
    metrics = outcome.plan.metrics
    assert metrics.arm_path_length_rad <= metrics.raw_arm_path_length_rad + 1e-9
    assert PlanChecker(world, graph, outcome.plan).run() == []
