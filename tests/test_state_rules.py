"""State rules (HPP's Rule over whole grasp states) and objects' grippers (magnets):
the language, the graph they give, and how the planner carries an object held by a magnet."""

from __future__ import annotations

import sysconfig
from pathlib import Path

import numpy as np
import pytest

from taskc.errors import SpecError
from taskc.graph import build_graph, goal_configuration
from taskc.graph.builder import carries_itself
from taskc.plan.grasp_targets import GraspTargets
from taskc.plan.path import grasped_objects
from taskc.spec.loader import load_spec, load_spec_text
from taskc.spec.rules import StateRules, allowed_grasps
from taskc.world import build_world

ROOT = Path(__file__).resolve().parent.parent
CONSTRUCTION = ROOT / "specs" / "hpp_benchmark" / "construction_set.yaml"
pytestmark = pytest.mark.skipif(
    not (Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "hpp_environments").is_dir(),
    reason="needs hpp-environments (pip install 'taskc[hpp]')")
RULES_START = "state_rules:\n"
RULES_END = "\ntask:\n"


def _with_rules(rules: str) -> str:
    """The construction set with its state rules replaced by ``rules`` (YAML list items)."""
    text = CONSTRUCTION.read_text()
    head, rest = text.split(RULES_START)
    _, tail = rest.split(RULES_END)
    return head + RULES_START + rules + "\n" + RULES_END + tail


def _errors(text: str):
    with pytest.raises(SpecError) as caught:
        load_spec_text(text, CONSTRUCTION, file="edited.yaml")
    return [i for i in caught.value.issues if i.severity == "error"]


def test_first_applying_rule_decides_and_unmatched_states_are_refused():
    spec = load_spec(CONSTRUCTION).spec
    spec.state_rules = load_spec_text(_with_rules(
        '  - {grippers: [r0/gripper], handles: [sphere1/handle], allow: false}\n'
        '  - {grippers: [r0/gripper, ".*"], handles: ["sphere.*/handle", ""]}'), CONSTRUCTION).spec.state_rules
    rules = StateRules(spec)
    assert rules(()) is False  # r0 holds nothing: "sphere.*/handle" does not match "", no rule applies
    assert rules((("r0/gripper", "sphere0/handle"),)) is True
    assert rules.decision((("r0/gripper", "sphere1/handle"),)) == (False, 0)  # the first rule applies
    assert rules((("r0/gripper", "sphere0/handle"), ("r1/gripper", "cylinder0/handle"))) is False


def test_without_state_rules_every_state_is_allowed():
    spec = load_spec(CONSTRUCTION).spec
    spec.state_rules = []
    assert StateRules(spec)((("r0/gripper", "sphere0/handle"), ("r1/gripper", "cylinder1/handle")))


def test_a_magnet_never_holds_its_own_object_nor_objects_a_cycle():
    spec = load_spec(CONSTRUCTION).spec
    allowed = allowed_grasps(spec)
    assert ("cylinder0/magnet0", "cylinder0/handle") not in allowed
    assert ("cylinder0/magnet0", "cylinder1/handle") in allowed
    objects = {"cylinder0/magnet0": "cylinder0", "cylinder1/magnet0": "cylinder1"}
    handles = {"cylinder0/handle": "cylinder0", "cylinder1/handle": "cylinder1"}
    assert carries_itself([("cylinder0/magnet0", "cylinder1/handle"), ("cylinder1/magnet0", "cylinder0/handle")],
                          objects, handles)
    assert not carries_itself([("cylinder0/magnet0", "cylinder1/handle")], objects, handles)


def test_the_construction_set_graph_has_the_nine_states_of_its_sequence():
    world = build_world(CONSTRUCTION)
    assert list(world.grippers)[:2] == ["r0/gripper", "r1/gripper"]  # robots' first, then the magnets
    assert world.grippers["cylinder0/magnet0"].object == "cylinder0"
    graph = build_graph(world, prune=False)
    grasp_states = [s for s in graph.states.values() if not s.is_waypoint]
    assert len(grasp_states) == 9
    assert graph.initial_state == "free"
    assert graph.goal_states == ["cylinder0/magnet0 grasps sphere0/magnet : cylinder0/magnet1 grasps sphere1/magnet"]
    final = graph.states[graph.goal_states[0]]
    assert set(final.placed) == {"cylinder0", "cylinder1"}  # the spheres hang on the magnets
    # attaching a sphere held by r0 is a grasp without placement: a pregrasp waypoint only
    attach = graph.chains["cylinder0/magnet0 > sphere0/magnet | 0-0:1-4"]
    assert [graph.transitions[t].kind for t in attach] == ["other", "grasp"]
    # the magnet's free rotation is a leaf parameter of every move while it holds the sphere
    assert any(c.name == "cylinder0/magnet0 grasps sphere0/magnet/complement"
               for c in graph.transitions[f"Loop | {final.abbrev}"].leaf_constraints)


def test_an_object_on_a_magnet_moves_with_what_carries_the_magnet():
    world = build_world(CONSTRUCTION)
    graph = build_graph(world, prune=False)
    carried = graph.states["r1/gripper grasps cylinder0/handle : cylinder0/magnet0 grasps sphere0/magnet"]
    assert grasped_objects(world, carried) == {"cylinder0": "r1/gripper", "sphere0": "r1/gripper"}
    both = graph.states["r0/gripper grasps sphere0/handle : r1/gripper grasps cylinder0/handle : "
                        "cylinder0/magnet0 grasps sphere0/magnet"]
    assert grasped_objects(world, both) == {"cylinder0": "r1/gripper", "sphere0": "r0/gripper"}
    # set down, the rod and what it carries stay where they are
    assert grasped_objects(world, graph.states[graph.goal_states[0]]) == {}
    q = goal_configuration(world)
    assert graph.states[graph.goal_states[0]].satisfied(q, 1e-3)


def test_state_rule_patterns_are_checked_where_written():
    errors = _errors(_with_rules('  - {grippers: ["r0/grip(per"], handles: [""]}\n'
                                 '  - {grippers: [r2/gripper], handles: [""]}\n'
                                 '  - {grippers: [".*"], handles: [sphere9/handle]}'))
    by_path = {e.path: e for e in errors}
    assert "invalid regular expression" in by_path["state_rules[0].grippers[0]"].message
    assert "matches no gripper" in by_path["state_rules[1].grippers[0]"].message
    assert "matches no handle" in by_path["state_rules[2].handles[0]"].message
    assert all(e.file == "edited.yaml" and e.line and e.column for e in errors)


def test_state_rule_patterns_are_paired():
    errors = _errors(_with_rules('  - {grippers: [r0/gripper, ".*"], handles: [""]}'))
    assert any(e.path.startswith("state_rules[0]") and "paired" in e.message for e in errors)


def test_an_object_gripper_may_not_share_a_frame_name():
    text = CONSTRUCTION.read_text().replace("      - name: magnet1\n", "      - name: handle\n", 1)
    errors = _errors(text)
    assert any(e.path == "objects[2].grippers[1].name" and "frame `cylinder0/handle`" in e.message
               for e in errors)


def test_the_goal_assembly_is_not_a_placement_but_an_unheld_sphere_is():
    # a sphere the goal leaves off both magnets must rest on the ground like any object
    text = CONSTRUCTION.read_text().replace("position: [0.062, -0.15, 0.025]", "position: [0.3, -0.15, 0.2]")
    world = build_world(load_spec_text(text, CONSTRUCTION))
    with pytest.raises(Exception, match="goal placement of `sphere1`"):
        build_graph(world, prune=False)


def test_a_move_that_makes_a_masked_grasp_aims_at_another_trees_free_rows():
    world = build_world(CONSTRUCTION)
    graph = build_graph(world, prune=False)
    aims = GraspTargets(graph, np.random.default_rng(0))
    pair = ("cylinder0/magnet0", "sphere0/magnet")
    assert pair in aims.complements and ("r0/gripper", "sphere0/handle") not in aims.complements  # rigid
    goal = graph.states[graph.goal_states[0]]
    aims.record(1, goal_configuration(world), goal.grasps, ())  # a goal tree's root
    attach = graph.transitions["cylinder0/magnet0 > sphere0/magnet | 0-0:1-4_12"]
    assert aims.made(attach) == [pair]
    assert aims.made(graph.transitions["cylinder0/magnet0 > sphere0/magnet | 0-0:1-4_01"]) == []
    expected = aims.complements[pair].rhs_of(goal_configuration(world))
    drawn = [aims.aims(attach, 0, lambda tree: tree) for _ in range(40)]
    assert 5 < sum(1 for d in drawn if d) < 35  # by draw, about half the time
    assert all(len(d) == 1 and d[0][0] is aims.complements[pair] and np.allclose(d[0][1], expected)
               for d in drawn if d)
    assert not any(aims.aims(attach, 1, lambda tree: tree) for _ in range(20))  # never its own tree's


def test_a_grasp_by_a_magnet_compiles_as_a_motion_and_lifts_name_the_robot_gripper():
    from types import SimpleNamespace

    from taskc.control.compiler import Roles, _by_robots, template_kind

    world = build_world(CONSTRUCTION)
    attach = Roles(set(), {("cylinder0/magnet0", "sphere0/magnet")}, "graph", gripper="cylinder0/magnet0")
    assert template_kind(world, SimpleNamespace(kind="grasp"), attach) == "other"
    assert "object's gripper" in attach.notes[0]
    by_hand = Roles(set(), {("r0/gripper", "sphere0/handle")}, "graph", gripper="r0/gripper")
    assert template_kind(world, SimpleNamespace(kind="grasp"), by_hand) == "grasp"
    assert _by_robots(world, {("r1/gripper", "cylinder0/handle"), ("cylinder0/magnet0", "sphere0/magnet")}) \
        == {("r1/gripper", "cylinder0/handle")}
