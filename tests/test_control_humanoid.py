"""TALOS compiled: its balance tasks in every stack, the floating base free, open-loop replay in PlaCo.

The plan is the session's real plan of ``specs/talos_box_flip.yaml`` (seed 0, ``real_plans``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

NAME = "talos_box_flip"


@pytest.fixture(scope="module")
def talos(real_plans):
    if real_plans.get(NAME) is None:
        pytest.fail(f"the planner found no plan for {NAME} with seed 0")
    from taskc.control import compile_bundle

    world, graph, plan = real_plans[NAME]
    return world, graph, plan, compile_bundle(plan, graph, world=world)


def test_every_stack_holds_the_feet_and_the_com_and_frees_the_base(talos):
    world, graph, _, bundle = talos
    feet = {name: graph.constraints[f"{name} on the ground"].target for name in world.feet}
    polygon = graph.constraints["talos/com in support"].polygon
    for segment in bundle.segments:
        types = [t.type for t in segment.tasks]
        assert types[:4] == ["joint_limits", "velocity_limits", "feet_contact", "com_in_support"], types
        assert [o.name for o in segment.omitted_tasks if o.name == "fixed_base"] == ["fixed_base"]
        contact = next(t for t in segment.tasks if t.type == "feet_contact")
        assert contact.level == 1 and contact.priority == "hard" and contact.robots == ["talos"]
        assert sorted(f"talos/{f.frame}" for f in contact.feet) == sorted(feet)
        for foot in contact.feet:
            target = feet[f"talos/{foot.frame}"]
            np.testing.assert_allclose(foot.placement[:3], target.translation, atol=1e-12)
        support = next(t for t in segment.tasks if t.type == "com_in_support").support[0]
        np.testing.assert_allclose(support.vertices, polygon)
        assert 0 < support.margin < graph.constraints["talos/com in support"].margin
    robot = bundle.manifest.robot("talos")
    assert not robot.fixed_base and "root_joint" not in robot.joints and len(robot.joints) == 32


def test_replay_keeps_the_feet_where_they_stand(talos, tmp_path):
    """Open loop in PlaCo: the feet are hard tasks, the grippers follow the plan within 1 mm."""
    from taskc.control import load_bundle, write_bundle
    from taskc.run.placo_stack import SegmentStack, build_placo_robot
    from taskc.run.replay import world_pose_function

    world, graph, _, bundle = talos
    loaded = load_bundle(write_bundle(bundle, tmp_path / "bundle"))
    robot = build_placo_robot(loaded.manifest, "talos")
    pose = world_pose_function(world)
    data = loaded.segment_data(0)
    robot.set_joints(dict(zip(robot.joints, data.q[0][world.robot_q["talos"]], strict=True)))
    stack = SegmentStack(robot, loaded.segments[0], data, loaded.manifest)
    stack.start(data.q[0], pose)
    worst = 0.0
    for k in range(len(data.q) - 1):
        stack.step(k, data.q[k], pose)
        for name in world.feet:
            link = name.split("/", 1)[1]
            target = graph.constraints[f"{name} on the ground"].target
            worst = max(worst, float(np.linalg.norm(robot.world_pose(link).translation - target.translation)))
    assert worst < 1e-4
    base = robot.wrapper.get_T_world_fbase()[:3, 3]
    assert np.linalg.norm(base - data.q[-1][world.bases["talos"].q_slice][:3]) < 1e-3


def test_the_hand_change_grasps_the_box_the_other_hand_carries(talos, tmp_path):
    """The second hand's grasp (the box held by the first hand) targets the box as the first hand carries it in
    PlaCo (a held frame), not a frame fixed in the world that the torso's motion would leave behind; open
    loop the grasp still ends on its reference."""
    from taskc.control import load_bundle, write_bundle
    from taskc.run.placo_stack import SegmentStack, build_placo_robot
    from taskc.run.replay import world_pose_function

    world, _, _, bundle = talos
    loaded = load_bundle(write_bundle(bundle, tmp_path / "bundle"))
    grasps = [i for i, s in enumerate(loaded.segments) if s.kind == "grasp"]
    index = grasps[1]
    segment, data = loaded.segments[index], loaded.segment_data(index)
    first = loaded.segments[grasps[0]].roles.gripper
    assert segment.roles.gripper != first
    robot = build_placo_robot(loaded.manifest, "talos")
    pose = world_pose_function(world)
    robot.wrapper.set_T_world_fbase(pin_se3(data.q[0][world.bases["talos"].q_slice]).homogeneous)
    robot.set_joints(dict(zip(robot.joints, data.q[0][world.robot_q["talos"]], strict=True)))
    stack = SegmentStack(robot, segment, data, loaded.manifest, held={segment.roles.object: first})
    (grasp,) = stack.relative
    assert grasp.carrier == first and grasp.frame_b == f"held/{first}/{segment.roles.object}"
    stack.start(data.q[0], pose)
    for k in range(len(data.q) - 1):
        stack.step(k, data.q[k], pose)
    now, target = stack.relative_poses()[grasp.entry.name]
    assert np.linalg.norm(now.actInv(target).translation) < 1e-3


def test_the_head_camera_servoes_the_approach_and_not_the_change_of_hands(talos, tmp_path):
    """The paper's box flip (VI, Fig. 8) on TALOS: the first grasp (the hand approaching the box on the table)
    is visual servoing on the head camera, the box's pose from its tags in the image and the hand's from the
    kinematic chain head -> hand (TALOS's hands carry no tag); the change of hands (the second hand's grasp,
    the first hand's release) is not, by the built-in templates' ``vision.hand_change: false``, and with
    ``hand_change: true`` it is decided by visibility instead."""
    from taskc.control import compile_bundle

    world, graph, plan, bundle = talos
    grasps = [s for s in bundle.segments if s.kind == "grasp"]
    approach, change = grasps[0], grasps[1]
    (task,) = [t for t in approach.tasks if t.type == "relative_pose"]
    assert approach.visual_servoing.used and task.measurement == "vision", approach.visual_servoing.reason
    assert task.visual_servoing.camera == "talos/head_camera" and task.visual_servoing.visibility.visible_fraction == 1
    assert f"{approach.roles.gripper} pose in talos/head_camera (kinematic chain: joint encoders)" \
        in task.measured_inputs
    release = next(s for s in bundle.segments if s.kind == "release")  # the first hand lets go of the box
    assert release.roles.gripper == approach.roles.gripper
    for segment in (change, release):
        assert not segment.visual_servoing.used and "change of hands" in segment.visual_servoing.reason
    templates = tmp_path / "templates"
    templates.mkdir()
    for kind in ("grasp", "release"):
        text = (Path(__file__).parents[1] / "templates" / f"{kind}.yaml").read_text()
        assert "hand_change: false" in text
        (templates / f"{kind}.yaml").write_text(text.replace("hand_change: false", "hand_change: true"))
    servoing = compile_bundle(plan, graph, templates, world=world)
    assert all("change of hands" not in servoing.segments[s.index].visual_servoing.reason for s in (change, release))


def test_taskc_run_refuses_what_the_legged_runtime_does_not_do(talos, tmp_path):
    from taskc.control import write_bundle
    from taskc.errors import TaskcError
    from taskc.run.legged import is_legged_bundle, run_legged_command

    _, _, _, bundle = talos
    directory = write_bundle(bundle, tmp_path / "bundle")
    assert is_legged_bundle(directory)
    with pytest.raises(TaskcError, match="does not support --faults, --gui"):
        run_legged_command(directory, tmp_path / "run", False, None, faults="f.yaml", gui=True, meshcat=False)


def pin_se3(xyzquat):
    import pinocchio as pin

    return pin.XYZQUATToSE3(np.asarray(xyzquat, dtype=float))
