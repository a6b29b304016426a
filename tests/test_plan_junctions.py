"""The junction pass (taskc.plan.junctions): a pregrasp junction on another inverse-kinematics branch
than its grasp (the approach swings the arm for a few centimetres of gripper motion) is re-chosen on
the grasp's branch by the real projector, every piece stays valid and the finished plan checks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from taskc.plan.detours import straight_piece
from taskc.plan.junctions import _project, joint_travel, rechoose_junctions
from taskc.plan.mrrt import ManipulationRRT, Piece

SPEC = Path(__file__).resolve().parents[1] / "specs" / "panda_pick_place.yaml"
#: an approach swinging more than this (rad of joint travel) is on another branch than its grasp
SWING = 1.5


@pytest.fixture(scope="module")
def swung():
    """A solved path whose pregrasp junction is replaced by a configuration of the same state and
    leaves on another branch (random guesses projected by the planner's own junction projection),
    with the transit and the approach re-made as valid straight pieces through it."""
    from taskc.graph import build_graph
    from taskc.world import build_world

    world = build_world(SPEC)
    graph = build_graph(world)
    planner = ManipulationRRT(world, graph, seed=0)
    result = planner.solve()
    assert result.success
    pieces = result.pieces
    k = [graph.transitions[p.transition].kind for p in pieces].index("grasp")
    transit, approach = pieces[k - 1], pieces[k]
    a, b = graph.transitions[transit.transition], graph.transitions[approach.transition]
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = _project(planner, transit, approach, world.random_configuration(rng))
        if q is None or joint_travel(planner, [Piece(b.name, [q, approach.qs[-1]], [0.0, 1.0])]) < SWING:
            continue
        first = straight_piece(planner, a, planner._leaf(a, transit.qs[0]), transit.qs[0], q)
        second = first and straight_piece(planner, b, planner._leaf(b, q), q, approach.qs[-1])
        if second:
            return world, graph, planner, pieces[:k - 1] + [first, second] + pieces[k + 1:], k, \
                joint_travel(planner, [approach])
    pytest.fail("no valid pregrasp on another branch among 200 draws")


def test_the_swinging_approach_gets_its_junction_back_on_the_grasp_branch(swung):
    world, graph, planner, pieces, k, original = swung
    before = joint_travel(planner, [pieces[k]])
    assert before > SWING
    fixed, moved = rechoose_junctions(planner, pieces)
    assert moved >= 1
    kinds = [graph.transitions[p.transition].kind for p in fixed]
    approach = fixed[kinds.index("grasp")]
    after = joint_travel(planner, [approach])
    assert after < 0.5 * before
    assert after < original + 0.1  # the search's own approach, projected from its neighbour
    assert np.array_equal(approach.qs[-1], pieces[k].qs[-1])  # the grasp (the contact's far end) did not move
    # the new junction is in the pregrasp state, on the transit's leaf and the approach's
    transit = fixed[kinds.index("grasp") - 1]
    junction = approach.qs[0]
    assert np.array_equal(transit.qs[-1], junction)
    assert graph.states[graph.transitions[transit.transition].target].residual(junction) < planner.threshold
    assert planner._leaf(graph.transitions[transit.transition], transit.qs[0]).holds(junction)
    assert world.within_limits(junction)
    # already on its neighbour's branch: a second pass moves nothing
    again, moved_again = rechoose_junctions(planner, fixed)
    assert moved_again == 0
    assert all(np.array_equal(x, y) for p, r in zip(again, fixed, strict=True) for x, y in zip(p.qs, r.qs, strict=True))


def test_the_finished_plan_has_a_short_approach_and_checks(swung, tmp_path):
    from taskc.plan.check import PlanChecker
    from taskc.plan.postprocess import finish_plan

    world, graph, planner, pieces, _k, _original = swung
    plan, metrics, _ = finish_plan(world, graph, planner, pieces, SPEC, tmp_path / "plan.json")
    assert metrics["junctions_rechosen"] >= 1
    grasp = next(s for s in plan.segments if s.kind == "grasp")
    robot = planner.robot_q_mask
    q = np.asarray(grasp.q)
    assert float(np.sum(np.linalg.norm(np.diff(q[:, robot], axis=0), axis=1))) < 1.0
    assert PlanChecker(world, graph, plan).run() == []
