"""`taskc validate` decides from the spec alone: grasp rules that leave a handle no gripper, goals out of reach."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from taskc.errors import SpecError
from taskc.spec.loader import load_spec_text
from taskc.spec.reach import chain_reach
from taskc.spec.resolve import resolve_path
from taskc.spec.rules import allowed_grasps, grasp_decisions
from taskc.spec.urdf_info import read_urdf

CORPUS = Path(__file__).resolve().parent / "spec_corpus"
#: The table top made 6 m wide, so that far placements rest on it (validate refuses an overhang).
BASE = (CORPUS / "valid_base.yaml").read_text().replace(
    "polygon: [[0.2, -0.6, 0], [0.8, -0.6, 0], [0.8, 0.6, 0], [0.2, 0.6, 0]]",
    "polygon: [[-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0]]")
GOAL = "cube: {pose: {position: [0.45, 0.15, 0.025]}}"
#: The Panda's joint origins from panda_link0 to panda_hand (URDF of pybullet_data).
PANDA_CHAIN = 0.333 + 0.316 + 0.0825 + math.hypot(0.0825, 0.384) + 0.088 + 0.107
PANDA_GRIPPER = 0.105


def _issues(text: str) -> list:
    try:
        return load_spec_text(text, CORPUS / "edited.yaml", file="edited.yaml").warnings
    except SpecError as error:
        return error.issues


def _with_goal(x: float, text: str = BASE) -> str:
    return text.replace(GOAL, f"cube: {{pose: {{position: [{x}, 0.15, 0.025]}}}}")


def test_panda_reach_is_the_sum_of_its_joint_offsets():
    info = read_urdf(resolve_path("pybullet_data:franka_panda/panda.urdf", CORPUS, [], what="URDF"))
    assert chain_reach(info, "panda_hand") == pytest.approx(PANDA_CHAIN)
    assert chain_reach(info, "panda_link0") == 0.0


def _urdf(tmp_path, joint: str) -> Path:
    path = tmp_path / "slider.urdf"
    path.write_text(f"""<robot name="slider"><link name="base"/><link name="carriage"/><link name="tool"/>
  <joint name="slide" type="{joint}"><parent link="base"/><child link="carriage"/>
    <origin xyz="0 0.3 0.4"/><limit lower="-0.2" upper="0.7" effort="1" velocity="1"/></joint>
  <joint name="mount" type="fixed"><parent link="carriage"/><child link="tool"/>
    <origin xyz="0.1 0 0"/></joint></robot>""")
    return path


@pytest.mark.parametrize("joint, reach", [("revolute", 0.5 + 0.1), ("prismatic", 0.5 + 0.7 + 0.1),
                                          ("floating", math.inf), ("planar", math.inf)])
def test_reach_of_each_joint_type(tmp_path, joint, reach):
    assert chain_reach(read_urdf(_urdf(tmp_path, joint)), "tool") == pytest.approx(reach)


def test_a_goal_within_the_bound_is_not_reported():
    limit = PANDA_CHAIN + PANDA_GRIPPER  # from the base at the origin, the handle at the object's origin
    assert _issues(_with_goal(math.sqrt((limit - 0.001) ** 2 - 0.15 ** 2 - 0.025 ** 2))) == []
    (issue,) = _issues(_with_goal(math.sqrt((limit + 0.001) ** 2 - 0.15 ** 2 - 0.025 ** 2)))
    assert issue.severity == "error" and "which reaches at most 1.42 m" in issue.message


def test_the_initial_pose_of_an_object_to_move_must_be_reachable_too():
    far_start = BASE.replace("cube: {pose: {position: [0.45, -0.15, 0.025]}}",
                             "cube: {pose: {position: [0.45, -1.6, 0.025]}}")
    (issue,) = _issues(far_start)
    assert issue.path == "task.initial.objects.cube.pose.position"
    assert "(initial pose)" in issue.message and "1.66 m from robot `panda`'s base" in issue.message


def test_an_object_that_stays_where_it_is_needs_no_reach():
    far = BASE.replace("[0.45, -0.15, 0.025]", "[2.0, 0.15, 0.025]")
    assert _issues(_with_goal(2.0, far)) == []


def test_a_handle_offset_extends_the_reach():
    offset = BASE.replace("pose: {position: [0, 0, 0], orientation: [1, 0, 0, 0]}",
                          "pose: {position: [0, 0, 0.6], orientation: [1, 0, 0, 0]}")
    assert _issues(_with_goal(1.9, offset)) == []
    (issue,) = _issues(_with_goal(2.1, offset))
    assert "reaches at most 2.02 m" in issue.message


def test_an_object_that_might_ride_on_another_gets_a_warning():
    tray = BASE.replace("environment:", """  - name: tray
    shape: {type: box, size: [0.2, 0.2, 0.02]}
    contact_surfaces:
      - name: top
        polygon: [[-0.1, -0.1, 0.01], [0.1, -0.1, 0.01], [0.1, 0.1, 0.01], [-0.1, 0.1, 0.01]]
environment:""").replace("      cube: {pose: {position: [0.45, -0.15, 0.025]}}",
                         "      cube: {pose: {position: [0.45, -0.15, 0.025]}}\n"
                         "      tray: {pose: {position: [0.6, 0.3, 0.01]}}")
    (issue,) = _issues(_with_goal(2.0, tray))
    assert issue.severity == "warning" and "unless it rides on another object" in issue.message


def test_a_floating_base_robot_is_not_judged():
    floating = BASE.replace("    urdf: pybullet_data:franka_panda/panda.urdf\n",
                            "    urdf: pybullet_data:franka_panda/panda.urdf\n"
                            "    base: floating\n    feet: [panda_link0]\n")
    # its base moves: the reach bound of a fixed base does not apply (the planner's reachability does)
    assert _issues(_with_goal(2.0, floating)) == []


def test_only_the_grippers_the_rules_allow_count():
    second = BASE.replace("robots:\n", """robots:
  - name: near
    urdf: pybullet_data:franka_panda/panda.urdf
    base_pose: {position: [1.6, 0, 0]}
    grippers:
      - {name: gripper, link: panda_hand, pose: {position: [0, 0, 0.105]}}
""", 1)
    assert _issues(_with_goal(2.0, second)) == []  # `near` reaches it; no rule names it: allowed
    forbidden = second + '  - {grippers: ["near/.*"], handles: [".*"], allow: false}\n'
    (issue,) = _issues(_with_goal(2.0, forbidden))
    assert "robot `panda`" in issue.message and "`near`" not in issue.message


def test_rules_forbidding_every_grasp_are_named_with_their_lines():
    rules = BASE + ('  - {grippers: ["panda/.*"], handles: [".*"], allow: false}\n'
                    '  - {grippers: [".*"], handles: ["cube/top"], allow: false}\n')
    (issue,) = _issues(rules)
    assert (issue.line, issue.column, issue.path) == (20, 9, "objects[0].handles[0]")
    assert "grasp_rules[2] (line 49) forbids it to every gripper" in issue.message
    two = BASE.replace("robots:\n", """robots:
  - name: other
    urdf: pybullet_data:franka_panda/panda.urdf
    grippers:
      - {name: gripper, link: panda_hand}
""", 1) + '  - {grippers: ["panda/.*"], handles: [".*"], allow: false}\n' \
       '  - {grippers: ["other/.*"], handles: [".*"], allow: false}\n'
    (issue,) = _issues(two)
    assert "grasp_rules[1] (line 52), grasp_rules[2] (line 53) forbid it" in issue.message


def test_the_last_matching_rule_decides():
    spec = load_spec_text(BASE + '  - {grippers: [".*"], handles: [".*"], allow: false}\n'
                          '  - {grippers: ["panda/gripper"], handles: ["cube/t.p"]}\n',
                          CORPUS / "edited.yaml").spec
    assert grasp_decisions(spec) == {("panda/gripper", "cube/top"): (True, 2)}
    assert allowed_grasps(spec) == {("panda/gripper", "cube/top"): 2}
