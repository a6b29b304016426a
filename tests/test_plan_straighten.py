"""Straightened transports (taskc.plan.straighten): on HPP's reference scene the box is carried
along the straight line between its preplacements, no length grows, and the plan checks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from taskc.plan.check import PlanChecker
from taskc.plan.planner import plan_world
from taskc.plan.straighten import _geodesic

SPEC = Path(__file__).resolve().parents[1] / "specs" / "hpp_panda_box.yaml"


def test_the_cartesian_line_interpolates_translation_linearly_and_rotation_on_its_geodesic():
    start = pin.SE3(pin.utils.rpyToMatrix(0.1, 0.0, 0.2), np.array([0.4, -0.15, 0.1]))
    end = pin.SE3(pin.utils.rpyToMatrix(0.1, 0.0, 1.0), np.array([0.4, 0.15, 0.1]))
    assert _geodesic(start, end, 0.0).isApprox(start) and _geodesic(start, end, 1.0).isApprox(end)
    middle = _geodesic(start, end, 0.5)
    np.testing.assert_allclose(middle.translation, [0.4, 0.0, 0.1], atol=1e-12)
    np.testing.assert_allclose(pin.log3(start.rotation.T @ middle.rotation),
                               0.5 * pin.log3(start.rotation.T @ end.rotation), atol=1e-12)


@pytest.fixture(scope="module")
def straightened(tmp_path_factory):
    """The first of seeds 0-4 whose plan has a straightened transport, with its world and graph."""
    from taskc.graph import build_graph
    from taskc.world import build_world

    world = build_world(SPEC)
    graph = build_graph(world)
    out = tmp_path_factory.mktemp("straighten") / "plan.json"
    for seed in range(5):
        outcome = plan_world(world, graph, SPEC, out, seed=seed)
        if outcome.success and outcome.plan.metrics.transports_straightened:
            return world, graph, outcome.plan
    pytest.fail("no plan of seeds 0-4 has a straightened transport")


def test_the_box_rides_the_straight_line_between_its_preplacements(straightened):
    world, _, plan = straightened
    metrics = plan.metrics
    # 5 cm up, 30 cm along the table, 5 cm down: the shortest box path with vertical lift and put
    assert metrics.object_path_length_m["box"] == pytest.approx(0.40, abs=2e-3)
    kinds = [s.kind for s in plan.segments]
    transport = plan.segments[kinds.index("lift") + 1]  # between the lift and the put
    assert transport.kind == "other" and kinds[kinds.index("lift") + 2] == "put"
    points = np.array([world.object_pose(q, "box").translation for q in transport.q])
    direction = (points[-1] - points[0]) / np.linalg.norm(points[-1] - points[0])
    offsets = points - points[0]
    off_line = offsets - np.outer(offsets @ direction, direction)
    assert np.max(np.linalg.norm(off_line, axis=1)) < 1e-3


def test_a_straightened_plan_checks(straightened):
    world, graph, plan = straightened
    assert PlanChecker(world, graph, plan).run() == []
