"""The search's speed mechanisms (issue 11/12): a loop's extension keeps a free beginning of a
colliding path, a connection is not tried back along the path it just refused, leaves are
cached, and the per-node arrays agree with the nodes.

Real planner, real TALOS (HPP's pyrene-on-the-ground) and the HPP Panda box scene.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from taskc.plan.context import PlanningContext
from taskc.plan.mrrt import ManipulationRRT
from taskc.plan.path import PROJECTED_SPACING

ROOT = Path(__file__).resolve().parent.parent
PYRENE = ROOT / "specs" / "hpp_benchmark" / "pyrene_on_the_ground.yaml"
PANDA_BOX = ROOT / "specs" / "hpp_panda_box.yaml"


@pytest.fixture(scope="module")
def pyrene():
    from taskc.graph import build_graph
    from taskc.world import build_world

    world = build_world(PYRENE)
    return world, build_graph(world)


def _planner(world, graph, seed=0, **kwargs) -> ManipulationRRT:
    return ManipulationRRT(world, graph, seed=seed, context=PlanningContext(world), **kwargs)


def _rooted(planner: ManipulationRRT):
    """The planner with its start and goal roots added (what ``solve`` does first)."""
    q_init = planner._project_on_state(planner.world.initial_configuration(),
                                       planner.graph.initial_state, "initial")
    root = planner._add_node(q_init, planner.start_state, 0)
    planner.parent.append(0)
    goals = []
    for q in planner._goal_configurations(q_init):
        planner.parent.append(len(planner.parent))
        goals.append(planner._add_node(q, planner.graph.goal_states[0], len(planner.parent) - 1))
    return root, goals


def test_a_colliding_loop_extension_keeps_a_free_beginning_on_the_leaf(pyrene):
    world, graph = pyrene
    planner = _planner(world, graph)
    root, _ = _rooted(planner)
    (loop,) = graph.transitions.values()
    assert loop.source == loop.target
    rng = np.random.default_rng(3)
    prefixes = 0
    for _ in range(40):
        q_rand = world.random_configuration(rng)
        collisions = planner.stats.transition(loop.name).failures["collision"]
        q_end, path = planner._step(loop, root.q, [q_rand], 0)
        if q_end is None or planner.stats.transition(loop.name).failures["collision"] == collisions:
            continue  # refused for another reason, or the whole path was free
        # the whole path collided (counted as such), yet the step made a node: a prefix
        prefixes += 1
        # the kept path starts at the node, ends at q_end, half of the straight parameter or less
        np.testing.assert_array_equal(path.qs[0], root.q)
        np.testing.assert_array_equal(path.qs[-1], q_end)
        assert 0.0 < path.s[-1] <= 0.5 and path.s == sorted(path.s)
        leaf = planner._leaf(loop, root.q)
        assert leaf.holds(q_end) and graph.states[loop.target].residual(q_end) < planner.threshold
        spacing = planner.validator.step * PROJECTED_SPACING * (1 + 1e-9)
        assert all(planner.metric.distance(a, b) <= spacing
                   for a, b in zip(path.qs, path.qs[1:], strict=False))
        planner.validator.use_leaf(leaf.grasped)
        assert not planner.validator.path_collision(path.qs, leaf.follow)
        if prefixes >= 2:
            break
    assert prefixes >= 1


def test_a_refused_connection_is_not_tried_back_along_the_same_path(pyrene):
    world, graph = pyrene
    planner = _planner(world, graph)
    root, goals = _rooted(planner)
    (loop,) = graph.transitions.values()
    planner._connect([root])
    made = planner.stats.connections_made
    # one goal tree, one candidate: the start -> goal path was tried, the goal -> start path (the
    # loop is its own reverse) was not
    assert planner.stats.transition(loop.name).tried == 1
    assert made == 0  # HPP's q1 -> q2 straight path hits the body: why the search is needed
    tried: set[str] = set()
    assert not planner._try_connect(root, goals[0], tried) and tried == {loop.name}
    before = planner.stats.transition(loop.name).tried
    assert not planner._try_connect(goals[0], root, skip={loop.name})
    assert planner.stats.transition(loop.name).tried == before


def test_pyrene_solves_within_a_small_budget_and_is_reproducible(pyrene):
    world, graph = pyrene
    runs = [_planner(world, graph, seed=8, max_iterations=200).solve() for _ in range(2)]
    assert all(r.success for r in runs)
    a, b = runs
    assert [p.transition for p in a.pieces] == [p.transition for p in b.pieces]
    for pa, pb in zip(a.pieces, b.pieces, strict=True):
        np.testing.assert_array_equal(np.array(pa.qs), np.array(pb.qs))


def test_leaves_are_cached_per_transition_and_node_with_read_only_parameters(pyrene):
    world, graph = pyrene
    planner = _planner(world, graph)
    root, _ = _rooted(planner)
    (loop,) = graph.transitions.values()
    leaf = planner._leaf(loop, root.q)
    assert planner._leaf(loop, root.q.copy()) is leaf
    rhs = planner._leaf_params(loop, root.q)
    assert not rhs.flags.writeable
    fresh = planner._leaf(loop, root.q, loop.constraints_with_rhs(loop.leaf_of(root.q)))
    assert fresh is not leaf
    q = world.random_configuration(np.random.default_rng(0))
    assert leaf.residual(q) == fresh.residual(q)


def test_per_node_arrays_agree_with_the_nodes_after_a_search():
    from taskc.graph import build_graph
    from taskc.world import build_world

    world = build_world(PANDA_BOX)
    graph = build_graph(world)
    planner = _planner(world, graph, seed=3, max_iterations=300)
    assert planner.solve().success
    nodes = planner.nodes
    np.testing.assert_array_equal(planner._roots(), [planner._find(n.tree) for n in nodes])
    np.testing.assert_array_equal(planner._node_movable[:len(nodes)],
                                  [any(s in planner._moves for s in n.states) for n in nodes])
    assert sorted(planner._goal_nodes) == [n.id for n in nodes if planner._is_goal(n)]
