"""Dense chains (taskc.plan.dense_chain): a floating-base robot's whole-body pieces between two
required stops timed as one trajectory, on their leaves, checked by `taskc check`."""

from __future__ import annotations

import numpy as np
import pytest

from taskc.plan.check import PlanChecker
from taskc.plan.dense_chain import split_dense_chains
from taskc.plan.trajectory import ChainPiece, must_stop

NAME = "talos_box_flip"


def test_chains_break_only_where_the_robot_must_stop():
    kinds = ["other", "grasp", "lift", "other", "grasp", "release", "other"]
    pieces = [ChainPiece(segment, kinds[segment], None, []) for segment in (0, 0, 1, 2, 3, 3, 4, 5, 6)]
    chains = split_dense_chains(pieces, kinds)
    # a grasp stops after it, a lift and a release before them; two pieces of one segment never
    assert chains == [[0, 1, 2], [3, 4, 5, 6], [7, 8]]


@pytest.fixture(scope="module")
def talos(real_plans):
    if real_plans.get(NAME) is None:
        pytest.fail(f"the planner found no plan for {NAME} with seed 0")
    return real_plans[NAME]


def test_talos_passes_its_free_knots_at_speed_and_checks_clean(talos):
    world, graph, plan = talos
    metrics = plan.metrics
    assert metrics.chains >= 1 and metrics.chains_rest_to_rest < metrics.chains
    assert metrics.duration_s < metrics.rest_to_rest_duration_s
    moving = 0
    for before, after in zip(plan.segments[:-1], plan.segments[1:], strict=True):
        np.testing.assert_array_equal(before.v[-1], after.v[0])
        if must_stop(before.kind, after.kind):
            assert not np.any(before.v[-1]), f"moving between {before.kind} and {after.kind}"
        else:
            moving += bool(np.any(before.v[-1]))
    assert moving >= 1  # a junction that need not stop is passed at speed
    violations = PlanChecker(world, graph, plan).run()
    assert not violations, "; ".join(v.format() for v in violations[:3])
