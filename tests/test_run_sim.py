"""The PyBullet simulation of a spec: the world's kinematics, grasps that hold, layouts, faults."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pybullet
import pytest
from run_scenes import ARM, solve_ik

from taskc.errors import SpecError
from taskc.run.sim import JointCommand, SimSettings, Simulation, SimulationBlowUp, SimulationError
from taskc.spec.loader import load_spec_text
from taskc.world import build_world

ROOT = Path(__file__).resolve().parent.parent
PICK_PLACE = ROOT / "specs" / "panda_pick_place.yaml"
BOX_FLIP = ROOT / "specs" / "dual_panda_box_flip.yaml"
CONTROL_DT = 0.002


@pytest.fixture(scope="module")
def world():
    return build_world(PICK_PLACE)


@pytest.fixture(scope="module")
def grasp(world):
    """(grasp configuration on the cube's handle top_x, the same 10 cm higher)."""
    q = world.initial_configuration()
    handle = world.frame_pose(q, "cube/top_x")
    q_grasp = solve_ik(world, q, "panda/gripper", handle, ARM)
    lifted = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.10])) * handle
    return q_grasp, solve_ik(world, q_grasp, "panda/gripper", lifted, ARM)


def worst_frame_error(world, sim, q) -> tuple[float, float, str]:
    """Largest position and rotation differences of the sim's and the world's frames at ``q``."""
    sim.reset(q)
    data = world.model.createData()
    pin.framesForwardKinematics(world.model, data, q)
    worst = (0.0, 0.0, "")
    for frame_id, frame in enumerate(world.model.frames):
        if frame.name == "universe":
            continue
        expected, actual = data.oMf[frame_id], sim.frame_pose(frame.name)
        position = float(np.linalg.norm(actual.translation - expected.translation))
        rotation = float(np.linalg.norm(pin.log3(expected.rotation.T @ actual.rotation)))
        worst = max(worst, (position, rotation, frame.name))
    return worst


@pytest.mark.parametrize("spec", [PICK_PLACE, BOX_FLIP], ids=lambda p: p.stem)
def test_every_world_frame_has_the_same_pose_in_the_simulation(spec):
    world = build_world(spec)
    rng = np.random.default_rng(3)
    with Simulation(world) as sim:
        assert set(sim.anchors) == {f.name for f in world.model.frames}
        for k in range(4):
            q = world.initial_configuration() if k == 0 else world.random_configuration(rng)
            position, rotation, name = worst_frame_error(world, sim, q)
            assert position <= 1e-5 and rotation <= 1e-5, (name, position, rotation)
            poses = sim.object_poses()
            for obj, info in world.objects.items():
                assert np.allclose(pin.SE3ToXYZQUAT(poses[obj])[:3], q[info.q_slice][:3], atol=1e-6)


OFFSET_COM_URDF = """<?xml version="1.0"?>
<robot name="block">
  <link name="base_link">
    <inertial>
      <origin xyz="0.01 -0.02 0.005" rpy="0.3 0 0.2"/>
      <mass value="0.2"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="2e-4" iyz="0" izz="2e-4"/>
    </inertial>
    <collision><geometry><box size="0.05 0.05 0.05"/></geometry></collision>
    <visual><geometry><box size="0.05 0.05 0.05"/></geometry></visual>
  </link>
</robot>
"""


def test_urdf_object_frame_is_its_root_link_not_its_centre_of_mass(tmp_path):
    (tmp_path / "block.urdf").write_text(OFFSET_COM_URDF)
    text = PICK_PLACE.read_text().replace("    shape: {type: box, size: [0.05, 0.05, 0.05]}\n",
                                          "    urdf: block.urdf\n")
    world = build_world(load_spec_text(text, tmp_path / "spec.yaml"))
    rng = np.random.default_rng(5)
    with Simulation(world) as sim:
        for _ in range(3):
            q = world.random_configuration(rng)
            position, rotation, name = worst_frame_error(world, sim, q)
            assert position <= 1e-5 and rotation <= 1e-5, (name, position, rotation)
            error = pin.log6(sim.object_poses()["cube"].inverse() * world.object_pose(q, "cube"))
            assert np.linalg.norm(error.vector) < 1e-6


def test_layouts_follow_the_world(world):
    with Simulation(world) as sim:
        assert list(sim.joint_names) == [world.q_names[i] for i in world.robot_q["panda"]]
        assert list(sim.q_index) == list(world.robot_q["panda"])
        assert sim.commanded_joints == sim.joint_names[:7]  # the fingers belong to the gripper
        measurement = sim.measure()
        assert measurement.t == 0.0
        assert np.allclose(
            measurement.positions, world.initial_configuration()[sim.q_index], atol=1e-9
        )
        with pytest.raises(ValueError):
            measurement.positions[0] = 1.0  # messages are immutable
        with pytest.raises(SimulationError, match="expected 7 positions"):
            sim.apply(JointCommand(np.zeros(9), np.zeros(9)))
        with pytest.raises(SimulationError, match="NaN"):
            sim.apply(JointCommand([np.nan] + [0.0] * 6, np.zeros(7)))
        with pytest.raises(SimulationError, match="whole number of physics steps"):
            sim.step(0.0015)
        sim.step(CONTROL_DT)
        assert sim.time == pytest.approx(CONTROL_DT)
        with pytest.raises(SimulationError, match="no gripper `panda/hand`"):
            sim.command_gripper("panda/hand", "close")


def test_position_control_tracks_a_moving_target(world, grasp):
    q_grasp, q_lift = grasp
    with Simulation(world) as sim:
        sim.reset(q_lift)
        worst = 0.0
        for i in range(250):
            s = (i + 1) / 250
            q = q_lift + s * (q_grasp - q_lift)
            sim.apply(JointCommand(q[:7], (q_grasp - q_lift)[:7] / 0.5))
            sim.step(CONTROL_DT)
            worst = max(worst, float(np.abs(sim.measure().positions[:7] - q[:7]).max()))
        assert worst < 2e-3


def lift_and_hold(sim, q_grasp, q_lift, fixed: bool):
    """Close on the cube, lift 10 cm in 1 s, hold 2 s: the cube's pose in the gripper after each."""

    def cube_in_gripper():
        return sim.frame_pose("panda/gripper").inverse() * sim.object_poses()["cube"]

    sim.reset(q_grasp)
    sim.apply(JointCommand(q_grasp[:7], np.zeros(7)))
    sim.command_gripper("panda/gripper", "close")
    sim.step(0.6)
    if fixed:
        sim.attach("panda/gripper", "cube")
    closed = cube_in_gripper()
    for i in range(500):
        s = (i + 1) / 500
        s = 3 * s * s - 2 * s**3
        sim.apply(JointCommand((q_grasp + s * (q_lift - q_grasp))[:7], np.zeros(7)))
        sim.step(CONTROL_DT)
    lifted = cube_in_gripper()
    sim.step(2.0)
    return closed, lifted, cube_in_gripper()


def test_friction_grasp_holds_the_cube(world, grasp):
    with Simulation(world) as sim:
        closed, lifted, held = lift_and_hold(sim, *grasp, fixed=False)
        fingers = sim.measure().positions[7:]
        assert np.allclose(fingers, 0.025, atol=1e-3)  # stopped on the 5 cm cube
        assert sim.object_poses()["cube"].translation[2] == pytest.approx(0.125, abs=2e-3)
        assert np.linalg.norm((closed.inverse() * lifted).translation) < 1e-3
        assert np.linalg.norm((lifted.inverse() * held).translation) < 1e-3
        with pytest.raises(SimulationError, match="grasp_mode `friction`"):
            sim.attach("panda/gripper", "cube")


def test_fixed_grasp_holds_exactly(world, grasp):
    with Simulation(world, SimSettings(grasp_mode="fixed")) as sim:
        closed, _, held = lift_and_hold(sim, *grasp, fixed=True)
        assert sim.attached("panda/gripper") == "cube"
        assert np.linalg.norm((closed.inverse() * held).translation) < 2e-5
        assert np.linalg.norm(pin.log3((closed.inverse() * held).rotation)) < 3e-4
        sim.detach("panda/gripper")
        sim.command_gripper("panda/gripper", "open")
        sim.step(0.5)
        assert (
            sim.object_poses()["cube"].translation[2] < 0.03
        )  # released, it falls back to the table


def test_geared_fingers_close_symmetrically_on_an_off_centre_cube(world, grasp):
    with Simulation(world) as sim:
        sim.reset(grasp[0])
        gripper, cube = sim.frame_pose("panda/gripper"), sim.object_poses()["cube"]
        offset = 0.01 * gripper.rotation[:, 1]  # along the fingers' closing axis
        sim.set_object_pose("cube", pin.SE3(cube.rotation, cube.translation + offset))
        sim.apply(JointCommand(grasp[0][:7], np.zeros(7)))
        sim.command_gripper("panda/gripper", "close")
        sim.step(0.6)
        left, right = sim.measure().positions[7:]
        assert abs(left - right) < 2e-4  # ungeared, the first finger to touch stays 0.7 mm ahead
        centred = gripper.inverse() * sim.object_poses()["cube"]
        assert abs(centred.translation[1]) < 1e-3


def test_open_gripper_releases(world, grasp):
    with Simulation(world) as sim:
        lift_and_hold(sim, *grasp, fixed=False)
        sim.command_gripper("panda/gripper", "open")
        sim.step(0.6)
        assert np.allclose(sim.measure().positions[7:], 0.04, atol=1e-3)
        assert sim.object_poses()["cube"].translation[2] < 0.03


def test_same_commands_same_physics(world, grasp):
    """Two simulations fed the same commands agree to the last bit (seeded runs reproduce)."""
    finals = []
    for _ in range(2):
        with Simulation(world) as sim:
            sim.reset(grasp[0])
            sim.apply(JointCommand(grasp[1][:7], np.zeros(7)))
            sim.command_gripper("panda/gripper", "close")
            sim.step(0.3)
            finals.append((sim.measure().positions, pin.SE3ToXYZQUAT(sim.object_poses()["cube"])))
    assert np.array_equal(finals[0][0], finals[1][0]) and np.array_equal(finals[0][1], finals[1][1])


def test_joint_offsets_shift_the_simulated_joints(world):
    settings = SimSettings(joint_offsets={"panda/panda_joint1": 0.05})
    with Simulation(world, settings) as sim, Simulation(world) as true_sim:
        q = world.initial_configuration()
        sim.reset(q)
        assert np.allclose(
            sim.measure().positions, q[sim.q_index], atol=1e-9
        )  # encoders say the model's q
        hand, model_hand = sim.frame_pose("panda/gripper"), true_sim.frame_pose("panda/gripper")
        assert (
            np.linalg.norm(hand.translation - model_hand.translation) > 0.01
        )  # but the arm is elsewhere
    with pytest.raises(SimulationError, match="unknown joints: panda/joint9"):
        Simulation(world, SimSettings(joint_offsets={"panda/joint9": 0.1}))


def test_gui_without_a_display_is_refused_not_fatal(world, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    with pytest.raises(SimulationError, match="needs a display"):
        Simulation(world, SimSettings(gui=True))


def test_blow_up_is_reported_with_the_body(world):
    with Simulation(world, SimSettings(max_object_speed=1.0)) as sim:
        T = sim.object_poses()["cube"]
        sim.set_object_pose("cube", pin.SE3(T.rotation, T.translation + np.array([0.0, 0.0, 1.0])))
        with pytest.raises(SimulationBlowUp, match="object `cube`") as raised:
            for _ in range(1000):
                sim.step(CONTROL_DT)
        assert 0.05 < raised.value.t < 0.2  # 1 m/s of free fall after about 0.1 s


def test_the_table_carries_its_surface(world):
    with Simulation(world) as sim:
        assert sim.surface_body("env/table_top") == "env/table"
        with pytest.raises(SimulationError, match="not an environment contact surface"):
            sim.surface_body("cube/bottom")


PHYSICS_KEYS = """
    inertia: [1.0e-4, 2.0e-4, 2.5e-4]
    friction: {lateral: 0.7, spinning: 0.002, rolling: 0.0001}
"""


def with_physics_keys(text: str) -> str:
    """The pick-and-place spec with the cube's inertia and friction, and the table's friction."""
    text = text.replace("    mass: 0.1\n", "    mass: 0.1\n" + PHYSICS_KEYS.lstrip("\n"))
    return text.replace(
        "      pose: {position: [0.5, 0, -0.025]}\n",
        "      pose: {position: [0.5, 0, -0.025]}\n      friction: {lateral: 0.4}\n",
    )


def test_spec_physics_keys_reach_pybullet():
    document = load_spec_text(with_physics_keys(PICK_PLACE.read_text()), PICK_PLACE)
    with Simulation(build_world(document)) as sim:
        cube = pybullet.getDynamicsInfo(sim.body_id("cube"), -1, physicsClientId=sim.client)
        assert cube[0] == pytest.approx(0.1)
        assert cube[2] == pytest.approx((1e-4, 2e-4, 2.5e-4))
        assert (cube[1], cube[7], cube[6]) == pytest.approx((0.7, 0.002, 0.0001))
        table = pybullet.getDynamicsInfo(sim.body_id("env/table"), -1, physicsClientId=sim.client)
        assert table[1] == pytest.approx(0.4)
        assert table[7] == pytest.approx(0.001)  # the documented default spinning friction


def test_shape_inertia_defaults_to_the_uniform_solid(world):
    with Simulation(world) as sim:
        cube = pybullet.getDynamicsInfo(sim.body_id("cube"), -1, physicsClientId=sim.client)
        assert cube[2] == pytest.approx([0.1 * (0.05**2 + 0.05**2) / 12] * 3)
        assert cube[1] == pytest.approx(1.0)  # default lateral friction


@pytest.mark.parametrize(
    "inertia, message",
    [
        ("[1.0e-4, 1.0e-4, 3.0e-4]", "triangle inequality"),
        ("[0.0, 1.0e-4, 1.0e-4]", "must be > 0"),
    ],
)
def test_unphysical_inertia_is_refused_with_its_position(inertia, message):
    text = PICK_PLACE.read_text().replace(
        "    mass: 0.1\n", f"    mass: 0.1\n    inertia: {inertia}\n"
    )
    with pytest.raises(SpecError) as raised:
        load_spec_text(text, PICK_PLACE)
    (issue,) = raised.value.issues
    assert (
        message in issue.message and issue.path == "objects[0].inertia" and issue.line is not None
    )


def test_negative_friction_is_refused():
    text = PICK_PLACE.read_text().replace(
        "    mass: 0.1\n", "    mass: 0.1\n    friction: {lateral: -1}\n"
    )
    with pytest.raises(SpecError) as raised:
        load_spec_text(text, PICK_PLACE)
    assert [i.path for i in raised.value.issues] == ["objects[0].friction.lateral"]
