"""World model: kinematics agree with PyBullet, collision pairs and checks behave."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pybullet
import pytest
from ruamel.yaml import YAML
from typer.testing import CliRunner

from taskc.cli import app
from taskc.world import build_world
from taskc.world.build import se3_from_pose


def _pybullet_link_poses(urdf_path, base_pose: pin.SE3, joint_values: dict[str, float]):
    """URDF link frames in the world, as PyBullet computes them."""
    client = pybullet.connect(pybullet.DIRECT)
    try:
        quaternion = pin.Quaternion(base_pose.rotation).coeffs()  # x, y, z, w
        body = pybullet.loadURDF(str(urdf_path), base_pose.translation.tolist(), quaternion.tolist(),
                                 useFixedBase=True, physicsClientId=client)
        poses = {}
        for index in range(pybullet.getNumJoints(body, physicsClientId=client)):
            info = pybullet.getJointInfo(body, index, physicsClientId=client)
            name = info[1].decode()
            if name in joint_values:
                pybullet.resetJointState(body, index, joint_values[name], physicsClientId=client)
        for index in range(pybullet.getNumJoints(body, physicsClientId=client)):
            link = pybullet.getJointInfo(body, index, physicsClientId=client)[12].decode()
            state = pybullet.getLinkState(body, index, computeForwardKinematics=True, physicsClientId=client)
            x, y, z, w = state[5]
            poses[link] = pin.SE3(pin.Quaternion(w, x, y, z).toRotationMatrix(), np.array(state[4]))
        return poses
    finally:
        pybullet.disconnect(client)


def _moved_base_spec(tmp_path, source):
    """The pick-and-place spec with the robot base moved and turned (tests the base pose)."""
    yaml = YAML()
    data = yaml.load(source.read_text())
    data["robots"][0]["base_pose"] = {"position": [0.1, -0.2, 0.05], "rpy": [0.0, 0.0, 0.7]}
    path = tmp_path / "moved.yaml"
    with open(path, "w") as stream:
        yaml.dump(data, stream)
    return path


@pytest.mark.parametrize("case", ["pick_place_moved_base", "dual_panda_box_flip"])
def test_gripper_handle_and_link_frames_agree_with_pybullet(tmp_path, pick_place_spec, case):
    """Every link, gripper and handle frame, for every robot of the spec, at 20 random configurations."""
    from taskc.spec.resolve import resolve_path

    spec = (_moved_base_spec(tmp_path, pick_place_spec) if case == "pick_place_moved_base"
            else pick_place_spec.parent / f"{case}.yaml")
    world = build_world(spec)
    rng = np.random.default_rng(7)
    worst_position, worst_rotation, compared = 0.0, 0.0, set()
    for _ in range(20):
        q = world.random_configuration(rng)
        expected = {}
        for robot in world.spec.robots:
            urdf = resolve_path(robot.urdf, world.spec_path.parent, robot.package_dirs, "URDF")
            joints = {name: float(q[world.joint_q_index(robot.name, name)])
                      for name in world.robot_joint_names[robot.name]}
            reference = _pybullet_link_poses(urdf, se3_from_pose(robot.base_pose), joints)
            expected |= {f"{robot.name}/{link}": pose for link, pose in reference.items()}
            for gripper in robot.grippers:
                expected[f"{robot.name}/{gripper.name}"] = reference[gripper.link] * se3_from_pose(gripper.pose)
        for obj in world.spec.objects:
            pose = world.object_pose(q, obj.name)
            for handle in obj.handles:
                expected[f"{obj.name}/{handle.name}"] = pose * se3_from_pose(handle.pose)
        for frame, pose in expected.items():
            ours = world.frame_pose(q, frame)
            compared.add(frame)
            worst_position = max(worst_position, np.linalg.norm(ours.translation - pose.translation))
            worst_rotation = max(worst_rotation, np.linalg.norm(pin.log3(ours.rotation.T @ pose.rotation)))
    assert set(world.grippers) | set(world.handles) <= compared
    assert worst_position <= 1e-6  # metres
    assert worst_rotation <= 1e-5  # radians: PyBullet reports link quaternions in single precision


def test_initial_configuration_is_collision_free(pick_place_world):
    q = pick_place_world.initial_configuration()
    assert pick_place_world.colliding_pairs(q) == []


def test_object_resting_on_table_is_not_colliding_but_sunk_object_is(pick_place_world):
    world = pick_place_world
    q = world.initial_configuration()
    z_index = world.objects["cube"].q_slice.start + 2
    q[z_index] = 0.0251  # bottom face 0.1 mm above the table top
    assert world.is_collision_free(q)
    q[z_index] = 0.015  # 1 cm into the table
    pairs = world.colliding_pairs(q)
    assert ("cube/base_link_0", "env/table/base_link_0") in pairs or \
        ("env/table/base_link_0", "cube/base_link_0") in pairs


def test_arm_hitting_table_is_reported(pick_place_world):
    world = pick_place_world
    q = world.initial_configuration()
    q[world.joint_q_index("panda", "panda_joint2")] = 1.7  # fold the arm forward, down into the table
    q[world.joint_q_index("panda", "panda_joint4")] = -0.1
    pairs = world.colliding_pairs(q)
    assert any("env/table" in a or "env/table" in b for a, b in pairs)


def test_new_data_gives_buffers_of_its_own(pick_place_world):
    """Kinematics and collision results written to one consumer's data leave the world's and
    another consumer's untouched."""
    world = pick_place_world
    free = world.initial_configuration()
    hitting = free.copy()
    hitting[world.joint_q_index("panda", "panda_joint2")] = 1.7
    hitting[world.joint_q_index("panda", "panda_joint4")] = -0.1
    mine, other = world.new_data(), world.new_data()
    assert mine.data is not other.data and mine.collision_data is not other.collision_data
    hand = world.model.getFrameId("panda/panda_hand")
    world.forward(free)
    at_free = world.data.oMf[hand].copy()
    pin.framesForwardKinematics(world.model, mine.data, hitting)
    assert world.data.oMf[hand].isApprox(at_free)
    assert not mine.data.oMf[hand].isApprox(at_free)
    assert world.is_collision_free(free, other)
    assert not world.is_collision_free(hitting, mine)
    assert world.colliding_pairs(hitting, mine) == world.colliding_pairs(hitting)
    assert world.colliding_pairs(free, other) == []


def test_static_pairs_dropped_but_table_vs_link1_kept(pick_place_world):
    names = [(pick_place_world.collision_model.geometryObjects[p.first].name,
              pick_place_world.collision_model.geometryObjects[p.second].name)
             for p in pick_place_world.collision_model.collisionPairs]
    flat = {frozenset(p) for p in names}
    assert frozenset(("panda/panda_link0_0", "env/table/base_link_0")) not in flat  # both static
    assert frozenset(("panda/panda_link1_0", "env/table/base_link_0")) in flat
    assert frozenset(("panda/panda_link1_0", "panda/panda_link2_0")) not in flat  # adjacent


def test_random_configurations_respect_limits_and_locks(pick_place_world):
    world = pick_place_world
    rng = np.random.default_rng(0)
    for _ in range(50):
        q = world.random_configuration(rng)
        assert world.within_limits(q)
        for index, value in world.locked_q.items():
            assert q[index] == value
        quaternion = q[world.objects["cube"].q_slice][3:]
        assert abs(np.linalg.norm(quaternion) - 1) < 1e-12


def test_inspect_json_lists_world(pick_place_spec):
    result = CliRunner().invoke(app, ["inspect", str(pick_place_spec), "--json"])
    assert result.exit_code == 0, result.output
    description = json.loads(result.output)
    assert description["nq"] == 16 and description["nv"] == 15
    assert description["active_dof"] == 13  # two locked fingers
    assert [g["name"] for g in description["grippers"]] == ["panda/gripper"]
    assert {h["name"] for h in description["handles"]} == {"cube/top_x", "cube/top_y"}
    assert description["collision_pairs"]["kept"] == len(description["collision_pairs"]["pairs"])


def test_view_writes_standalone_html(tmp_path, pick_place_spec):
    out = tmp_path / "scene.html"
    result = CliRunner().invoke(app, ["view", str(pick_place_spec), "--html", str(out), "--geometry", "collision"])
    assert result.exit_code == 0, result.output
    text = out.read_text()
    assert text.startswith("<!DOCTYPE html>") or "<html" in text[:200]
    assert "cube" in text


@pytest.mark.parametrize("missing", ["pybullet_data:no_such_robot/robot.urdf", "nowhere/robot.urdf"])
def test_missing_urdf_names_where_it_looked(tmp_path, pick_place_spec, missing):
    yaml = YAML()
    data = yaml.load(pick_place_spec.read_text())
    data["robots"][0]["urdf"] = missing
    path = tmp_path / "bad.yaml"
    with open(path, "w") as stream:
        yaml.dump(data, stream)
    from taskc.errors import TaskcError

    with pytest.raises(TaskcError) as error:
        build_world(path)
    assert missing in str(error.value)


def test_view_open_serves_a_live_viewer_and_stops_on_sigterm(pick_place_spec):
    """`taskc view --open` prints a URL that serves the viewer; terminated, it takes its meshcat server along."""
    import re
    import signal
    import subprocess
    import sys
    import time
    import urllib.request

    process = subprocess.Popen([sys.executable, "-m", "taskc", "view", str(pick_place_spec), "--open"],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    url = None
    try:
        deadline = time.monotonic() + 90
        while url is None and time.monotonic() < deadline:
            line = process.stdout.readline()
            if not line:
                break
            match = re.search(r"live viewer at (http://\S+)", line)
            url = match.group(1) if match else None
        assert url, "no URL printed"
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200
            assert b"<html" in response.read(2000).lower()
    finally:
        process.send_signal(signal.SIGTERM)
        process.wait(timeout=20)
    time.sleep(0.5)
    with pytest.raises(OSError):  # the meshcat server is gone with the command
        urllib.request.urlopen(url, timeout=5)
