"""Timing across pieces (taskc.plan.trajectory): where the robot stops, C1 blends, one trajectory per chain."""

from __future__ import annotations

import numpy as np
import pytest

from taskc.plan.check import PlanChecker
from taskc.plan.planner import plan_world
from taskc.plan.timing import joint_limits
from taskc.plan.trajectory import (
    ChainPiece,
    RobotCoordinates,
    chain_points,
    must_stop,
    split_chains,
    time_chain,
)


class _FreeLeaf:
    """A leaf any robot motion stays on (free motion of the pick-and-place: the cube stays)."""

    needs_projection = False
    grasped: dict = {}

    def __init__(self, q0):
        self.q0 = q0

    def follow(self, q):
        return q


def test_the_robot_stops_at_gripper_actions_and_contact_changes_only():
    assert must_stop("grasp", "lift")  # the gripper closes
    assert must_stop("put", "release")  # contact made, then the gripper opens
    assert must_stop("other", "release") and must_stop("other", "lift")
    assert not must_stop("other", "grasp")  # free motion into the approach
    assert not must_stop("lift", "other") and not must_stop("other", "put")  # lift, transport, put
    assert not must_stop("release", "other") and not must_stop("loop", "other")


@pytest.fixture(scope="module")
def corner(pick_place_world):
    """Two straight free motions of the Panda meeting at a 90 degree corner in joints 1 and 2."""
    world = pick_place_world
    q0 = world.initial_configuration()
    j1, j2 = world.joint_q_index("panda", "panda_joint1"), world.joint_q_index("panda", "panda_joint2")
    qa, qk, qb = q0.copy(), q0.copy(), q0.copy()
    qk[j1] += 0.8
    qb[j1] += 0.8
    qb[j2] += 0.5
    leaf = _FreeLeaf(q0)
    return world, [ChainPiece(0, "other", leaf, [qa, qk]), ChainPiece(0, "other", leaf, [qk, qb])]


def test_a_corner_is_blended_through_its_knot_with_one_tangent(corner):
    world, chain = corner
    from taskc.plan.context import PlanningContext

    coords = RobotCoordinates(world, PlanningContext(world).robot_v_index)
    assert coords.ok
    xs, ends = chain_points(chain, coords, np.inf)
    knot = chain[0].qs[-1][coords.q_index]
    np.testing.assert_array_equal(xs[ends[0]], knot)  # the path passes through the knot
    before = xs[ends[0]] - xs[ends[0] - 1]
    after = xs[ends[0] + 1] - xs[ends[0]]
    cosine = before @ after / np.linalg.norm(before) / np.linalg.norm(after)
    assert cosine > 0.99  # no corner left at the knot (it was 90 degrees)
    assert split_chains(chain, ["other"], coords) == [[0, 1]]


def test_a_chain_passes_its_knot_at_speed_within_the_limits(corner):
    world, chain = corner
    from taskc.plan.context import PlanningContext
    from taskc.plan.validation import PathValidator

    context = PlanningContext(world)
    coords = RobotCoordinates(world, context.robot_v_index)
    vmax, amax = joint_limits(world)
    timed = time_chain(world, chain, coords, vmax, amax, PathValidator(context, 0.01))
    assert timed is not None
    (t0, q0, v0), (t1, q1, v1) = timed
    np.testing.assert_array_equal(q0[-1], chain[0].qs[-1])  # the knot sample is the knot
    np.testing.assert_array_equal(q1[0], chain[1].qs[0])
    np.testing.assert_array_equal(v0[-1], v1[0])
    assert np.linalg.norm(v0[-1]) > 0.3  # not at rest there
    assert np.all(v0[0] == 0) and np.all(v1[-1] == 0)  # rest at the chain's ends
    for times, _, vs in timed:
        limited = np.isfinite(vmax)
        assert np.all(np.abs(vs[:, limited]) <= vmax[limited] * (1 + 1e-9))
        acc = np.diff(vs[:, limited], axis=0) / np.diff(times)[:, None]
        assert np.all(np.abs(acc) <= amax[limited] * (1 + 1e-9))
        assert np.all(np.diff(times) > 0) and np.all(np.diff(times) <= 0.01 + 1e-12)


def test_a_plan_is_faster_than_rest_to_rest_and_stops_where_it_must(pick_place_world, tmp_path):
    from taskc.graph import build_graph

    world = pick_place_world
    graph = build_graph(world)
    outcome = plan_world(world, graph, world.spec_path, tmp_path / "plan.json", seed=0)
    assert outcome.success
    plan = outcome.plan
    metrics = plan.metrics
    assert metrics.chains >= 2 and metrics.chains_rest_to_rest < metrics.chains
    assert metrics.duration_s < metrics.rest_to_rest_duration_s
    moving = 0
    for before, after in zip(plan.segments[:-1], plan.segments[1:], strict=True):
        np.testing.assert_array_equal(before.v[-1], after.v[0])
        if must_stop(before.kind, after.kind):
            assert np.all(before.v[-1] == 0), (before.kind, after.kind)
        else:
            moving += bool(np.any(before.v[-1] != 0))
    assert moving >= 2
    assert np.all(plan.segments[0].v[0] == 0) and np.all(plan.segments[-1].v[-1] == 0)
    assert PlanChecker(world, graph, plan).run() == []
