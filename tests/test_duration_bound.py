"""The lower bound on the duration through a plan's junctions (taskc.plan.duration_bound)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskc.plan.duration_bound import duration_lower_bound, monotone_runs, rest_to_rest_1d, stretch_bound
from taskc.plan.timing import joint_limits


def test_one_joint_rest_to_rest():
    assert rest_to_rest_1d(0.2, 2.0, 5.0) == pytest.approx(2 * math.sqrt(0.2 / 5))  # triangle
    assert rest_to_rest_1d(3.0, 2.0, 5.0) == pytest.approx(3.0 / 2.0 + 2.0 / 5.0)  # trapezoid
    assert rest_to_rest_1d(0.0, 2.0, 5.0) == 0.0


def test_a_joint_stops_where_it_turns_back():
    assert monotone_runs(np.array([0.0, 1.0, 3.0, 2.0, 2.0, 4.0])) == pytest.approx([3.0, 1.0, 2.0])
    assert monotone_runs(np.array([1.0, 1.0])) == [0.0]
    # two joints: the slower one bounds; passing a knot in the same direction costs nothing
    xs = np.array([[0.0, 0.0], [0.5, 0.1], [1.0, 0.0]])
    vmax, amax = np.array([2.0, 2.0]), np.array([5.0, 5.0])
    assert stretch_bound(xs, vmax, amax) == pytest.approx(rest_to_rest_1d(1.0, 2.0, 5.0))


class _Segment:
    def __init__(self, kind, q):
        self.kind, self.q = kind, q


def test_the_bound_restarts_at_every_required_stop(pick_place_world):
    world = pick_place_world
    vmax, amax = joint_limits(world)
    q0 = world.initial_configuration()
    j1 = world.joint_q_index("panda", "panda_joint1")
    qa, qb, qc = q0.copy(), q0.copy(), q0.copy()
    qb[j1] += 0.5
    qc[j1] += 1.0
    v1 = world.model.idx_vs[world.model.getJointId("panda/panda_joint1")]
    one = rest_to_rest_1d(0.5, vmax[v1], amax[v1])
    # free motion into the approach: passed at speed; grasp then lift: a stop in between
    through = duration_lower_bound(world.model, [_Segment("other", [qa, qb]), _Segment("grasp", [qb, qc])],
                                   vmax, amax)
    stopped = duration_lower_bound(world.model, [_Segment("grasp", [qa, qb]), _Segment("lift", [qb, qc])],
                                   vmax, amax)
    assert through == pytest.approx(rest_to_rest_1d(1.0, vmax[v1], amax[v1]))
    assert stopped == pytest.approx(2 * one)


def test_the_example_plan_is_not_faster_than_its_bound(pick_place_world, pick_place_spec, tmp_path):
    from taskc.graph import build_graph
    from taskc.plan.planner import plan_world

    world = pick_place_world
    plan = plan_world(world, build_graph(world), pick_place_spec, tmp_path / "p.plan.json", seed=0).plan
    vmax, amax = joint_limits(world)
    bound = duration_lower_bound(world.model, plan.segments, vmax, amax)
    assert 0.5 * plan.duration_s < bound <= plan.duration_s
