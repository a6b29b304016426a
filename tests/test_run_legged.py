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


def test_falls_name_their_cause():
    upright = pin.SE3(np.eye(3), np.array([0.0, 0.0, 1.0]))
    assert fall_of(upright, upright, 0.5) is None
    sunk = pin.SE3(np.eye(3), np.array([0.0, 0.0, 1.0 - FALL_DROP - 0.01]))
    fall = fall_of(upright, sunk, 2.5)
    assert fall.t == 2.5 and "below its initial height" in fall.cause
    tilted = pin.SE3(pin.rpy.rpyToMatrix(FALL_TILT + 0.1, 0.0, 0.0), np.array([0.0, 0.0, 1.0]))
    assert "tilted 0.600 rad from upright" in fall_of(upright, tilted, 1.0).cause
