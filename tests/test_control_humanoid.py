"""TALOS compiled: its balance tasks in every stack, the floating base free, open-loop replay in PlaCo.

The plan is the session's real plan of ``specs/talos_box_flip.yaml`` (seed 0, ``real_plans``).
"""

from __future__ import annotations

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
