"""Graph construction from specs written in code: state counts, rules, waypoints, pruning, bad input."""

from __future__ import annotations

import json
import re

import pytest

from taskc.errors import GraphError, TaskcError
from taskc.graph import build_graph, count_grasp_states

READY = {"panda_joint1": 0.0, "panda_joint2": -0.785, "panda_joint3": 0.0, "panda_joint4": -2.356,
         "panda_joint5": 0.0, "panda_joint6": 1.571, "panda_joint7": 0.785}
GRIPPER_LINKS = ["panda_hand", "panda_link7", "panda_link6"]
BOTTOM = [[-0.025, -0.025, -0.025], [-0.025, 0.025, -0.025], [0.025, 0.025, -0.025], [0.025, -0.025, -0.025]]


def make_spec(tmp_path, ng=1, handles=(1,), size=0.05, table_x=0.5, goal_shift=0.3, rules=(), name="generated"):
    """A Panda with ``ng`` grippers (frames on successive links), one cube per entry of ``handles``."""
    grippers = [{"name": f"g{i}", "link": GRIPPER_LINKS[i], "pose": {"position": [0, 0, 0.105 if i == 0 else 0.0]},
                 "clearance": 0.05, "bodies": ["panda_hand", "panda_leftfinger", "panda_rightfinger"] if i == 0 else []}
                for i in range(ng)]
    half = size / 2
    objects, initial, goal = [], {}, {}
    for k, nh in enumerate(handles):
        objects.append({
            "name": f"cube{k}", "shape": {"type": "box", "size": [size] * 3},
            "handles": [{"name": f"h{j}", "pose": {"position": [0, 0, 0], "rpy": [3.14159, 0, 0.5 * j]},
                         "clearance": 0.025, "approach_axis": [0, 0, 1]} for j in range(nh)],
            "contact_surfaces": [{"name": "bottom", "polygon": [[x * size / 0.05, y * size / 0.05, -half]
                                                                for x, y, _ in BOTTOM]}],
        })
        y = -0.3 + 0.15 * k
        initial[f"cube{k}"] = {"pose": {"position": [table_x - 0.05, y, half]}}
        goal[f"cube{k}"] = {"pose": {"position": [table_x - 0.05 + goal_shift * (k == 0), y, half]}}
    spec = {
        "version": 1, "name": name,
        "robots": [{"name": "panda", "urdf": "pybullet_data:franka_panda/panda.urdf",
                    "locked_joints": {"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04},
                    "grippers": grippers}],
        "objects": objects,
        "environment": {
            "obstacles": [{"name": "table", "shape": {"type": "box", "size": [0.6, 1.2, 0.05]},
                           "pose": {"position": [table_x, 0, -0.025]}}],
            "contact_surfaces": [{"name": "top", "polygon": [[table_x - 0.3, -0.6, 0], [table_x + 0.3, -0.6, 0],
                                                             [table_x + 0.3, 0.6, 0], [table_x - 0.3, 0.6, 0]]}]},
        "task": {"initial": {"robots": {"panda": READY}, "objects": initial}, "goal": {"objects": goal}},
        "grasp_rules": list(rules),
        "planner": {"pruning_tries": 20},
    }
    path = tmp_path / f"{name}.yaml"
    # YAML is a superset of JSON; one key per line so that positions mean something.
    path.write_text(json.dumps(spec, indent=2))
    return path


def world_of(path):
    from taskc.world import build_world

    return build_world(path)


@pytest.mark.parametrize("ng,handles", [(1, (1,)), (1, (3,)), (2, (2,)), (2, (1, 2)), (3, (2,)), (2, (2, 2))])
def test_grasp_state_count(tmp_path, ng, handles):
    nh = sum(handles)
    graph = build_graph(world_of(make_spec(tmp_path, ng, handles)), prune=False)
    grasp_states = [s for s in graph.states.values() if s.kind == "grasp-state"]
    assert len(grasp_states) == count_grasp_states(ng, nh)
    # every state: each gripper at most once, each handle at most once
    for s in grasp_states:
        assert len({g for g, _ in s.grasps}) == len(s.grasps) == len({h for _, h in s.grasps})
    # waypoints: 3 when the object was placed, 1 for a handover; 8 or 4 elementary transitions
    placed_additions = handover_additions = 0
    for s in grasp_states:
        held = {h.split("/")[0] for _, h in s.grasps}
        free_grippers = ng - len(s.grasps)
        for h in graph.world.handles:
            if h in {x for _, x in s.grasps}:
                continue
            if h.split("/")[0] in held:
                handover_additions += free_grippers
            else:
                placed_additions += free_grippers
    kinds = graph.counts()["states"]
    assert kinds.get("intersec", 0) == kinds.get("preplace", 0) == placed_additions
    assert kinds.get("pregrasp", 0) == placed_additions + handover_additions
    assert len(graph.transitions) == len(grasp_states) + 8 * placed_additions + 4 * handover_additions
    assert sum(t.kind == "loop" for t in graph.transitions.values()) == len(grasp_states)
    assert all(t.weight == 0 for t in graph.transitions.values() if t.kind == "loop")


def test_handover_names_and_kinds(tmp_path):
    graph = build_graph(world_of(make_spec(tmp_path, 2, (2,))), prune=False)
    s = "panda/g0 grasps cube0/h0"
    assert graph.states[s].abbrev == "0-0"
    pre = graph.states["panda/g1 > cube0/h1 | 0-0_pregrasp"]
    assert pre.kind == "pregrasp" and pre.between == (s, "panda/g0 grasps cube0/h0 : panda/g1 grasps cube0/h1")
    t = graph.transitions["panda/g1 > cube0/h1 | 0-0_12"]
    assert (t.kind, t.source, t.target, t.containing_state) == (
        "grasp", pre.name, "panda/g0 grasps cube0/h0 : panda/g1 grasps cube0/h1", s)
    assert graph.transitions["panda/g1 < cube0/h1 | 0-0:1-1_21"].kind == "release"
    assert "panda/g1 > cube0/h1 | 0-0_intersec" not in graph.states
    assert graph.chains["panda/g1 > cube0/h1 | 0-0"] == ["panda/g1 > cube0/h1 | 0-0_01", "panda/g1 > cube0/h1 | 0-0_12"]


def test_rules_filter_pairs(tmp_path):
    rules = [{"grippers": ["panda/g1"], "handles": [".*"], "allow": False},
             {"grippers": ["panda/g1"], "handles": ["cube0/h1"], "allow": True}]
    graph = build_graph(world_of(make_spec(tmp_path, 2, (2,), rules=rules)), prune=False)
    pairs = {p for s in graph.states.values() for p in s.grasps}
    assert pairs == {("panda/g0", "cube0/h0"), ("panda/g0", "cube0/h1"), ("panda/g1", "cube0/h1")}
    assert len([s for s in graph.states.values() if s.kind == "grasp-state"]) == 1 + 3 + 1


def test_bad_input_handle_nobody_may_take(tmp_path):
    """`taskc validate` refuses such rules; the graph still refuses them in a document edited in code."""
    from taskc.spec.loader import load_spec
    from taskc.spec.models import GraspRule

    path = make_spec(tmp_path, 1, (2,))
    document = load_spec(path)
    document.spec.grasp_rules = [GraspRule(grippers=[".*"], handles=["cube0/h1"], allow=False)]
    with pytest.raises(GraphError) as info:
        build_graph(world_of(document), prune=False)
    message = str(info.value)
    assert "cube0/h1" in message and "objects[0].handles[1]" in message and "grasp_rules[0]" in message
    line = int(re.search(re.escape(str(path)) + r":(\d+)", message).group(1))
    assert '"name": "h1"' in path.read_text().splitlines()[line - 1] or "h1" in path.read_text().splitlines()[line]


def test_bad_input_goal_off_every_surface(tmp_path):
    path = make_spec(tmp_path, 1, (1,), goal_shift=0.5)  # 0.15 m beyond the table's edge
    with pytest.raises(TaskcError) as info:  # refused by the spec's own check already (the graph's test)
        build_graph(world_of(path), prune=False)
    message = str(info.value)
    assert "task.goal.objects.cube0" in message and "too close to the edge" in message
    assert re.search(re.escape(str(path)) + r":\d+", message)


def test_prune_gripper_always_in_collision(tmp_path):
    """A 0.3 m cube held at its centre: the hand is inside it in every grasp/pregrasp configuration."""
    path = make_spec(tmp_path, 1, (1,), size=0.3, goal_shift=0.0)
    graph = build_graph(world_of(path))
    reasons = {p.name: p.reason for p in graph.pruned}
    assert reasons == {"panda/g0 grasps cube0/h0": "collision",
                       "panda/g0 > cube0/h0 | f_pregrasp": "collision",
                       "panda/g0 > cube0/h0 | f_intersec": "collision",
                       "panda/g0 > cube0/h0 | f_preplace": "collision"}
    assert "panda/" in graph.pruned[0].detail and "cube0/" in graph.pruned[0].detail
    assert list(graph.states) == ["free"] and list(graph.transitions) == ["Loop | f"]
    assert graph.tries == {"free": 1}


def test_prune_unreachable_then_goal_error(tmp_path):
    """The table 1.3 m away: no configuration grasps the cube on it; moving the cube is then impossible.

    (Within the 1.42 m bound `taskc validate` checks: the Panda's shoulder is 0.33 m up and it
    reaches about 1 m from there.)
    """
    path = make_spec(tmp_path, 1, (1,), table_x=1.3, goal_shift=0.1)
    world = world_of(path)
    unpruned = build_graph(world, prune=False)
    assert len(unpruned.states) == 5
    with pytest.raises(GraphError) as info:
        build_graph(world)
    message = str(info.value)
    assert "cube0" in message and "pruned" in message and "f_pregrasp" in message
    from taskc.graph.prune import prune

    prune(unpruned, tries=10)
    reasons = {p.name: p.reason for p in unpruned.pruned}
    assert reasons["panda/g0 > cube0/h0 | f_pregrasp"] == "no-configuration"
    assert reasons["panda/g0 > cube0/h0 | f_intersec"] == "no-configuration"
    assert "panda/g0 grasps cube0/h0" in unpruned.states  # reachable alone, but no chain leads to it
    assert unpruned.transitions_from("free") == [unpruned.transitions["Loop | f"]]


def test_two_grippers_eight_handles_give_every_grasp_state(tmp_path):
    """Build time is benchmarks/graph_build.py's; here the count of grasp states."""
    world = world_of(make_spec(tmp_path, 2, (4, 4)))
    graph = build_graph(world, prune=False)
    assert len([s for s in graph.states.values() if s.kind == "grasp-state"]) == count_grasp_states(2, 8)
