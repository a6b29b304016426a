"""The Newton projector: convergence from random starts, constraints and limits satisfied, leaves kept."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from taskc.graph import Projector, build_graph

SPEC = Path(__file__).resolve().parent.parent / "specs" / "hpp_panda_box.yaml"


@pytest.fixture(scope="module")
def graph():
    from taskc.world import build_world

    return build_graph(build_world(SPEC), prune=False)


def check(world, result, constraints, threshold=1e-4):
    assert result.success
    assert result.residual < threshold
    independent = np.concatenate([c.difference(c.value(result.q), rhs) for c, rhs in constraints])
    assert np.linalg.norm(independent) < threshold  # re-evaluated, not the projector's own number
    assert world.within_limits(result.q)
    for index, value in world.locked_q.items():
        assert result.q[index] == value
    for info in world.objects.values():
        assert np.isclose(np.linalg.norm(result.q[info.q_slice][3:]), 1.0)


def test_convergence_from_random_starts(graph):
    world = graph.world
    projector = Projector(world)
    rng = np.random.default_rng(0)
    rates = {}
    for name in ("free", "panda/gripper grasps box/handle", "panda/gripper > box/handle | f_intersec"):
        state = graph.states[name]
        items = [(c, None) for c in state.constraints]
        successes = 0
        for _ in range(40):
            result = projector.project(world.random_configuration(rng), state.constraints)
            assert result.iterations <= projector.max_iterations
            if result.success:
                successes += 1
                check(world, result, items)
        rates[name] = successes / 40
        # with restarts, always
        for _ in range(10):
            result = projector.project(world.random_configuration(rng), state.constraints, rng=rng, restarts=30)
            check(world, result, items)
    assert rates["free"] == 1.0 and rates["panda/gripper grasps box/handle"] >= 0.9
    assert rates["panda/gripper > box/handle | f_intersec"] >= 0.3


def test_leaf_is_kept(graph):
    """rhs_of(project(q, leaf = rhs)) == rhs: a projection lands on the requested leaf."""
    world = graph.world
    projector = Projector(world)
    rng = np.random.default_rng(1)
    q0 = world.initial_configuration()
    approach = graph.transitions["panda/gripper > box/handle | f_01"]
    rhs = approach.leaf_of(q0)
    assert rhs.shape == (3,)  # x, y, yaw of the box in the table polygon
    target = graph.states[approach.target]
    for _ in range(10):
        constraints = target.constraints + approach.split_leaf(rhs)
        result = projector.project(world.random_configuration(rng), constraints, rng=rng, restarts=30)
        check(world, result, [(c, None) for c in target.constraints] + approach.split_leaf(rhs))
        assert np.allclose(approach.leaf_of(result.q), rhs, atol=1e-4)
        assert np.allclose(world.object_pose(result.q, "box").translation, [0.45, -0.15, 0.0251], atol=1e-4)
    # and another leaf: the box elsewhere on the table, turned (its whole bottom on the table: the
    # centre 0.2 m off the polygon's long axis; 0.3 m, on the edge, overhangs and is no placement)
    other = rhs + np.array([0.1, 0.1, 1.0])
    result = projector.project(q0, approach.constraints_with_rhs(other), rng=rng, restarts=30)
    check(world, result, approach.constraints_with_rhs(other))
    assert np.allclose(approach.leaf_of(result.q), other, atol=1e-4)


def test_masks_locked_and_limits(graph):
    """A target out of reach: the projector fails cleanly, within limits, locked joints untouched."""
    world = graph.world
    projector = Projector(world, max_iterations=20)
    q = world.initial_configuration()
    box = world.objects["box"].q_slice
    q[box.start:box.start + 3] = [3.0, 0.0, 0.0251]  # 3 m away
    grasp = graph.constraints["panda/gripper grasps box/handle"]
    leaf = graph.transitions["Loop | f"].split_leaf(graph.transitions["Loop | f"].leaf_of(q))
    result = projector.project(q, [grasp, graph.constraints["place_box"]] + leaf)
    assert not result.success and result.iterations == 20
    assert world.within_limits(result.q)
    for index, value in world.locked_q.items():
        assert result.q[index] == value
