"""The joint calibration on rendered detections: far table tags must not lock it on a wrong estimate.

Pick-and-place campaign trial 9 (rendered vision) dropped the cube 0.16 s into the lift. Its first
image, from the ready pose, saw table tags 2 and 3 at 0.6 m (23 px wide): the detector's poses were
3.6-4.9 deg off, so the camera pose they give is ~45 mm off. Weighed like any image (4 mm / 1.5 deg),
it moved the offset estimate to 30-50 mrad the wrong way, the covariance collapsed, and the chi-square
gate then refused every later image, the near ones (< 0.5 mm) included: 1 update, 73 rejected; the
gripper believed 45 mm off for the whole run, and the lift, servoing the cube against the table
through that camera pose, pressed the hand down on the cube until the fingers gave way. Rendered
detections now carry their pose covariance (corner noise through the PnP Jacobian; the tags of one
body in one image solved as one PnP), which the calibration adds to its noise: the far image barely
moves it and the near ones correct it (measured: 11.3 mm uncalibrated, 35.8 mm after the far image and
47.5 mm after ten near ones before; 7.5 mm and 1.7 mm now).

Real PyBullet (TinyRenderer), pupil-apriltags and OpenCV, the example's world, trial 9's joint
offsets, no added noise.
"""

from __future__ import annotations

import numpy as np
import pytest

from taskc.graph import build_graph
from taskc.run.estimation import Estimator
from taskc.run.sim import SimSettings, Simulation
from taskc.run.vision import RenderedVision
from taskc.world import build_world

CAMERA = "panda/wrist_camera"
#: campaign trial 9's joint calibration errors (rad), panda_joint1..7
OFFSETS = [-0.011148, 0.019739, -0.013272, 0.019878, -0.000821, 0.001984, -0.019403]
#: the pregrasp of trial 9's plan (seed 9, handle top_x): table tags 4 and 9 at 0.16-0.2 m
PREGRASP = [-0.1883, 0.2164, -0.1247, -2.4859, 0.0625, 2.6999, 0.4188]


def _images(sim, vision, estimator, state, count):
    """``count`` camera images (one per 34 ms) with the arm holding still, folded into ``estimator``."""
    for _ in range(count):
        observations = vision.update()
        estimator.update(sim.time, sim.measure().positions, observations, [state])
        sim.step(0.034)  # a whole number of physics steps, one image each


def _camera_error_m(world, sim, estimator) -> float:
    """How far the estimated camera (corrected kinematics) is from the simulated one."""
    believed = world.frame_pose(estimator.q_measured, world.model.getFrameId(CAMERA))
    return float(np.linalg.norm(believed.translation - sim.frame_pose(CAMERA).translation))


@pytest.fixture(scope="module")
def scene(pick_place_spec):
    world = build_world(pick_place_spec)
    return world, build_graph(world)


def test_far_table_tags_do_not_lock_the_calibration(scene):
    world, graph = scene
    offsets = {f"panda/panda_joint{k + 1}": value for k, value in enumerate(OFFSETS)}
    with Simulation(world, SimSettings(joint_offsets=offsets)) as sim:
        q = world.initial_configuration()
        sim.reset(q)
        vision = RenderedVision(sim)
        estimator = Estimator(world, graph, sim.q_index)
        estimator.reset(q, graph.initial_state)
        uncalibrated = _camera_error_m(world, sim, estimator)
        _images(sim, vision, estimator, graph.initial_state, 1)  # the ready pose: tags 2, 3 at 0.6 m
        calibration = estimator.calibrations["panda"]
        after_far = _camera_error_m(world, sim, estimator)
        q[world.robot_q["panda"][:7]] = PREGRASP
        sim.reset(q)
        _images(sim, vision, estimator, graph.initial_state, 10)  # near tags 4 and 9
        near = _camera_error_m(world, sim, estimator)
    # the far image may not make things much worse (it moved the camera estimate ~45 mm before)
    assert after_far < uncalibrated + 0.01, (uncalibrated, after_far)
    # the near images are taken, and the camera is where it is (before: 45 mm, every image refused)
    assert calibration.updates >= 10 and near < 0.005, (calibration.updates, calibration.rejected, near)
