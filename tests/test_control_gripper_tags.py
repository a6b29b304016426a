"""Tags on grippers: a camera that is not on the gripper's rigid body must measure the gripper too (eq. 7).

Variants of the example spec: a tag stuck on the back of the hand, and the camera moved
from the hand (eye-in-hand: the gripper's pose in the camera frame is a constant) to the
forearm (``panda_link5``, another rigid body: the gripper's pose must be measured, by its
tag when it carries one, else through the robot's own kinematic chain camera -> gripper).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from control_synth import synthetic_plan

from taskc.control.compiler import compile_bundle
from taskc.errors import SpecError
from taskc.spec import load_spec
from taskc.world import build_world
from taskc.world.build import se3_from_pose

ROOT = Path(__file__).resolve().parent.parent
BODIES = "bodies: [panda_hand, panda_leftfinger, panda_rightfinger]\n"
GRIPPER_TAG = "        tags: [{id: 7, size: 0.03, pose: {position: [0, 0.04, -0.06], rpy: [1.5708, 0, 0]}}]\n"
CAMERA_LINK = "      link: panda_hand\n      # On a bracket"
#: The example cube's tags: its top and its four sides.
CUBE_TAGS = [f"cube/tag{i}" for i in (0, 11, 12, 13, 14)]


def _variant(tmp_path_factory, name: str, gripper_tag: bool, forearm_camera: bool, tag_id: int = 7) -> Path:
    text = (ROOT / "specs" / "panda_pick_place.yaml").read_text()
    assert BODIES in text and CAMERA_LINK in text
    if gripper_tag:
        text = text.replace(BODIES, BODIES + GRIPPER_TAG.replace("id: 7", f"id: {tag_id}"), 1)
    if forearm_camera:
        text = text.replace(CAMERA_LINK, "      link: panda_link5\n      # On a bracket", 1)
    path = tmp_path_factory.mktemp(name) / "spec.yaml"
    path.write_text(text)
    return path


def _grasp_decision(world):
    """The vision decision of the grasp segment's relative-pose task."""
    plan = synthetic_plan(world)
    bundle = compile_bundle(plan, world=world)
    grasp = next(s for s in bundle.segments if s.kind == "grasp")
    return next(t for t in grasp.tasks if t.type == "relative_pose").visual_servoing


def test_gripper_tag_frame_is_on_the_gripper(tmp_path_factory):
    world = build_world(_variant(tmp_path_factory, "tagged", gripper_tag=True, forearm_camera=False))
    rng = np.random.default_rng(3)
    tag = world.spec.robots[0].grippers[0].tags[0]
    for _ in range(5):
        q = world.random_configuration(rng)
        expected = world.frame_pose(q, "panda/gripper") * se3_from_pose(tag.pose)
        ours = world.frame_pose(q, "panda/gripper/tag7")
        assert np.allclose(ours.homogeneous, expected.homogeneous, atol=1e-12)


def test_eye_in_hand_needs_no_gripper_tag(tmp_path_factory):
    world = build_world(_variant(tmp_path_factory, "eye_in_hand", gripper_tag=True, forearm_camera=False))
    decision = _grasp_decision(world)
    assert decision.used is True, decision.reason
    # the hand's own tag is not needed: the camera is on the hand
    assert decision.tags == CUBE_TAGS


def test_untagged_gripper_off_the_camera_body_is_measured_through_the_kinematic_chain(tmp_path_factory):
    """The robot's own gripper without a tag: its pose in the forearm camera comes from the joints
    (as a humanoid's head camera has its hands), so only the cube's tags must be visible."""
    world = build_world(_variant(tmp_path_factory, "forearm", gripper_tag=False, forearm_camera=True))
    plan = synthetic_plan(world)
    bundle = compile_bundle(plan, world=world)
    grasp = next(s for s in bundle.segments if s.kind == "grasp")
    task = next(t for t in grasp.tasks if t.type == "relative_pose")
    assert task.visual_servoing.used is True, task.visual_servoing.reason
    assert set(task.visual_servoing.tags) <= set(CUBE_TAGS)
    assert "panda/gripper pose in panda/wrist_camera (kinematic chain: joint encoders)" in task.measured_inputs


def test_camera_off_the_gripper_looks_for_the_gripper_tag(tmp_path_factory):
    world = build_world(_variant(tmp_path_factory, "forearm_tagged", gripper_tag=True, forearm_camera=True))
    decision = _grasp_decision(world)
    assert set(decision.tags) == {*CUBE_TAGS, "panda/gripper/tag7"}
    assert decision.visibility.samples > 0


def test_tag_ids_are_unique_across_objects_and_grippers(tmp_path_factory):
    path = _variant(tmp_path_factory, "duplicate", gripper_tag=True, forearm_camera=False, tag_id=0)
    with pytest.raises(SpecError) as error:
        load_spec(path)
    issue = next(i for i in error.value.issues if "tag id 0" in i.message)
    assert issue.path == "robots[0].grippers[0].tags[0].id" and issue.line is not None
