"""Shortcut on the HPP reference scene: plans still pass the checker (detours: tests/test_plan_detours.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from taskc.plan.check import PlanChecker
from taskc.plan.planner import plan_world

SPEC = Path(__file__).resolve().parents[1] / "specs" / "hpp_panda_box.yaml"
REGRASP_SEED = 24  # this seed's raw path once put the box down on the way and grasped it again


@pytest.fixture(scope="module")
def world_graph():
    from taskc.graph import build_graph
    from taskc.world import build_world

    world = build_world(SPEC)
    return world, build_graph(world)


def test_plan_after_shortcut_passes_check(world_graph, tmp_path):
    world, graph = world_graph
    outcome = plan_world(world, graph, SPEC, tmp_path / "plan.json", seed=REGRASP_SEED)
    assert outcome.success
    metrics = outcome.plan.metrics
    assert metrics.arm_path_length_rad <= metrics.raw_arm_path_length_rad + 1e-9
    assert PlanChecker(world, graph, outcome.plan).run() == []
