"""TALOS standing in PyBullet (base free, feet on the ground by friction, joints position-controlled),
and falls reported with their cause."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from taskc.run.legged import FALL_DROP, FALL_TILT, LeggedSimulation, fall_of

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def world():
    from taskc.world import build_world

    return build_world(ROOT / "specs" / "talos_box_flip.yaml")


def test_talos_stands_still_on_its_feet(world):
    sim = LeggedSimulation(world, "talos")
    try:
        q = world.initial_configuration()
        sim.reset(q)
        initial = sim.base_pose()
        sim.step(1000)  # 1 s at 1 kHz, motors holding the half-sitting posture
        base = sim.base_pose()
        assert fall_of(initial, base, 1.0) is None
        assert abs(base.translation[2] - initial.translation[2]) < 0.03
        assert np.linalg.norm(base.translation[:2] - initial.translation[:2]) < 0.02
        measured = sim.measure()
        np.testing.assert_allclose(measured[world.robot_q["talos"]], q[world.robot_q["talos"]], atol=0.02)
        box = world.objects["box"].q_slice
        np.testing.assert_allclose(measured[box][:3], q[box][:3], atol=2e-3)  # on the table, untouched
    finally:
        sim.close()


def _placo_talos(world):
    """TALOS in PlaCo from the spec's URDF (geometry dropped: PlaCo needs the kinematics only)."""
    import xml.etree.ElementTree as ET

    import placo

    from taskc.spec.resolve import resolve_path

    robot = world.spec.robots[0]
    path = resolve_path(robot.urdf, world.document.base_dir, robot.package_dirs, "URDF")
    root = ET.parse(path).getroot()
    for link in root.findall("link"):
        for element in link.findall("visual") + link.findall("collision"):
            link.remove(element)
    return placo.RobotWrapper(str(path), 0, ET.tostring(root, encoding="unicode"))


def test_soles_hold_while_the_base_shifts_its_weight(world):
    """The box flip's base swings 12 cm over one foot: two stiff legs on the ground then push on each other
    (100-400 N of tangential force). Closed loop as the runtime runs it (PlaCo's hard foot tasks from the
    measured base and encoders, 500 Hz), the base swinging 4 cm sideways and back in 2 s: without friction
    anchors the soles crept 0.5-0.8 mm here (and 11-14 mm in the flip's first 11 s); with them < 0.05 mm."""
    import placo

    sim = LeggedSimulation(world, "talos")
    try:
        sim.reset(world.initial_configuration())
        robot = _placo_talos(world)
        base = world.bases["talos"].q_slice

        def sync():
            q = sim.measure()
            robot.set_T_world_fbase(pin.XYZQUATToSE3(q[base]).homogeneous)
            for joint, value in zip(sim.joints, q[sim.q_index], strict=True):
                robot.set_joint(joint, float(value))
            robot.update_kinematics()

        sync()
        solver = placo.KinematicsSolver(robot)
        soles = ("left_sole_link", "right_sole_link")
        tasks = [solver.add_frame_task(sole, robot.get_T_world_frame(sole)) for sole in soles]
        for sole, task in zip(soles, tasks, strict=True):
            task.configure(sole, "hard", 1.0, 1.0)
        start = robot.get_T_world_frame("base_link")[:3, 3].copy()
        pelvis = solver.add_position_task("base_link", start)
        pelvis.configure("pelvis", "soft", 1.0)
        solver.add_regularization_task(1e-6)
        solver.dt = 0.002
        before = {sole: sim.robot_link_pose(sole).translation.copy() for sole in soles}
        for k in range(1000):
            sync()
            pelvis.target_world = start + np.array([0.0, 0.04 * np.sin(np.pi * k / 500.0), 0.0])
            solver.solve(True)
            robot.update_kinematics()
            sim.command(np.array([robot.get_joint(j) for j in sim.joints]), np.zeros(len(sim.joints)))
            sim.step(2)
        for sole in soles:
            assert np.linalg.norm(sim.robot_link_pose(sole).translation[:2] - before[sole][:2]) < 2e-4, sole
        assert fall_of(pin.SE3(np.eye(3), start), sim.base_pose(), sim.time) is None
    finally:
        sim.close()


def test_falls_name_their_cause():
    upright = pin.SE3(np.eye(3), np.array([0.0, 0.0, 1.0]))
    assert fall_of(upright, upright, 0.5) is None
    sunk = pin.SE3(np.eye(3), np.array([0.0, 0.0, 1.0 - FALL_DROP - 0.01]))
    fall = fall_of(upright, sunk, 2.5)
    assert fall.t == 2.5 and "below its planned height" in fall.cause
    tilted = pin.SE3(pin.rpy.rpyToMatrix(FALL_TILT + 0.1, 0.0, 0.0), np.array([0.0, 0.0, 1.0]))
    assert "tilted 0.600 rad from its planned orientation" in fall_of(upright, tilted, 1.0).cause
    # a base the plan itself leans (the pelvis 0.6 rad, the torso back over it) has not fallen there
    assert fall_of(tilted, tilted, 1.0) is None
    fallen_further = pin.SE3(tilted.rotation @ pin.rpy.rpyToMatrix(0.0, FALL_TILT + 0.1, 0.0), tilted.translation)
    assert "tilted 0.600 rad from its planned orientation" in fall_of(tilted, fallen_further, 1.0).cause
