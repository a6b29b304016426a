"""Joint calibration errors against the closed loop: the online calibration from the table tags.

A miscalibrated arm is at ``q + offset`` when its encoders read ``q``: its kinematics put the
camera and the gripper about a centimetre from where they are. These tests build the
detections a camera on the true arm would make (real Pinocchio kinematics of the example's
world, the tags the visibility test says it sees) and check the calibration filter and the
estimate against the truth, then run the example miscalibrated in PyBullet.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from taskc.control.visibility import ENVIRONMENT, VisibilityChecker, cameras, tags
from taskc.run.calibration import JointCalibration, revolute_joints
from taskc.run.estimation import Estimator
from taskc.run.vision import TagObservation

OFFSETS = np.array([0.02, -0.02, 0.015, 0.02, -0.015, 0.02, -0.02])
CAMERA = "panda/wrist_camera"
GRIPPER = "panda/gripper"
FAULTS = Path(__file__).resolve().parent.parent / "specs" / "faults" / "joint_offsets.yaml"


def _truth(world, q_encoders, T_grasp):
    """The true configuration for these encoders: offsets added, the cube held by the true gripper."""
    q_true = q_encoders.copy()
    q_true[world.robot_q["panda"][:7]] += OFFSETS
    world.set_object_pose(q_true, "cube", world.frame_pose(q_true, GRIPPER) * T_grasp)
    return q_true


def _seen(world, q_true, t):
    """What the wrist camera of the true arm detects at ``q_true`` (exact poses)."""
    camera = cameras(world)["panda"]
    checker = VisibilityChecker(world)
    T_world_camera = world.frame_pose(q_true, camera.frame_id)
    return [TagObservation(t, CAMERA, tag.tag_id, T_world_camera.actInv(world.frame_pose(q_true, tag.frame_id)))
            for tag in tags(world)[ENVIRONMENT] + tags(world)["cube"] if checker.view(q_true, camera, tag).visible]


@pytest.fixture(scope="module")
def put_scene(real_plans):
    """The example's put (encoders along the plan, the true arm offset), one image per sample:
    ``(world, graph, [(t, q_encoders, q_true, observations)])``."""
    world, graph, plan = real_plans["panda_pick_place"]
    put = next(s for s in plan.segments if s.kind == "put")
    first = np.array(put.q[0])
    T_grasp = world.frame_pose(first, GRIPPER).actInv(world.object_pose(first, "cube"))
    samples = []
    for k, q in enumerate(put.q):
        q_encoders = np.array(q)
        q_true = _truth(world, q_encoders, T_grasp)
        samples.append((k / 30, q_encoders, q_true, _seen(world, q_true, k / 30)))
    ids = {o.tag_id for *_, observations in samples for o in observations}
    cube = _cube_tags(world)
    assert ids & cube and ids - cube, f"the put should see a cube's tag and a table tag: {ids}"
    return world, graph, samples


def _cube_tags(world) -> set[int]:
    """The ids of the cube's tags (its top and, in the example, its sides)."""
    return {tag.tag_id for tag in tags(world)["cube"]}


def _full_view(samples, world):
    """The first sample whose image shows a cube's tag and a table tag."""
    cube = _cube_tags(world)
    return next(s for s in samples if {o.tag_id for o in s[3]} & cube and {o.tag_id for o in s[3]} - cube)


def _estimator(world, graph):
    return Estimator(world, graph, np.arange(world.nq)[world.robot_q["panda"]])


def _encoders(world, q):
    return q[world.robot_q["panda"]]


def _run(world, graph, samples):
    estimator = _estimator(world, graph)
    estimate = None
    for t, q_encoders, _, observations in samples:
        estimate = estimator.update(t, _encoders(world, q_encoders), observations, [])
    return estimator, estimate


def test_the_filter_recovers_the_offsets_from_varied_views(pick_place_world):
    """Exact camera poses at varied configurations make all 7 offsets observable."""
    world = pick_place_world
    model = world.model
    data = model.createData()
    names, q_index, v_index = revolute_joints(model, "panda")
    assert names == [f"panda_joint{i}" for i in range(1, 8)]
    calibration = JointCalibration(names, q_index, v_index)
    camera = model.getFrameId(CAMERA)
    rng = np.random.default_rng(0)
    for _ in range(60):
        q = world.random_configuration(rng)
        q_true = q.copy()
        q_true[q_index] += OFFSETS
        assert calibration.update(model, data, q, camera, world.frame_pose(q_true, camera))
    np.testing.assert_allclose(calibration.offsets, OFFSETS, atol=1e-3)
    # a measurement half a metre off is a misdetection, not a calibration: rejected, nothing moves
    before = calibration.offsets.copy()
    wrong = world.frame_pose(q_true, camera)
    assert not calibration.update(model, data, q, camera, pin.SE3(wrong.rotation, wrong.translation + 0.5))
    assert calibration.rejected == 1
    np.testing.assert_array_equal(calibration.offsets, before)


def test_table_tags_put_the_camera_and_the_gripper_where_they_are(put_scene):
    world, graph, samples = put_scene
    _, estimate = _run(world, graph, samples)
    _, q_encoders, q_true, _ = samples[-1]
    assert set(estimate.calibration) == {"panda"}
    q_corrected = estimate.q_measured
    for frame in (CAMERA, GRIPPER):
        estimated, true = world.frame_pose(q_corrected, frame), world.frame_pose(q_true, frame)
        uncorrected = world.frame_pose(q_encoders, frame)
        assert np.linalg.norm(uncorrected.translation - true.translation) > 5e-3  # the error is not small
        assert np.linalg.norm(estimated.translation - true.translation) < 1e-3, frame
        assert np.linalg.norm(pin.log3(estimated.rotation.T @ true.rotation)) < np.radians(0.2), frame
    cube = world.object_pose(q_corrected, "cube")
    assert np.linalg.norm(cube.translation - world.object_pose(q_true, "cube").translation) < 1e-3


def test_the_grasp_is_measured_through_the_camera_whatever_the_calibration(put_scene):
    """The wrist camera and the gripper are one rigid body: the grasp estimate is exact from the
    first image on, before the calibration has converged (eq. 7)."""
    world, graph, samples = put_scene
    estimator = _estimator(world, graph)
    t, q_encoders, q_true, observations = _full_view(samples, world)
    estimator.update(t, _encoders(world, q_encoders), observations, [])
    assert estimator.calibrations["panda"].updates == 1
    estimator.grasped("cube", GRIPPER)
    estimator.update(t + 0.002, _encoders(world, q_encoders), observations, [])
    true_grasp = world.frame_pose(q_true, GRIPPER).actInv(world.object_pose(q_true, "cube"))
    assert estimator.grasp_of("cube").isApprox(true_grasp, 1e-9)


def test_a_late_detection_is_taken_where_the_arm_was(put_scene):
    """Latency: the image of time 0 arrives at 0.1 s, after the arm moved; it is evaluated at the
    encoders of time 0, so the estimate is the one without latency."""
    world, graph, samples = put_scene
    t, q_encoders, _, observations = _full_view(samples, world)
    observations = [TagObservation(0.0, o.camera, o.tag_id, o.T_camera_tag) for o in observations]
    on_time = _estimator(world, graph).update(0.0, _encoders(world, q_encoders), observations, [])
    late = _estimator(world, graph)
    late.update(0.0, _encoders(world, q_encoders), [], [])
    moved = _encoders(world, q_encoders) + 0.05
    estimate = late.update(0.1, moved, observations, [])
    np.testing.assert_allclose(list(estimate.calibration["panda"].values()),
                               list(on_time.calibration["panda"].values()), atol=1e-12)
    assert world.object_pose(estimate.q_measured, "cube").isApprox(world.object_pose(on_time.q_measured, "cube"),
                                                                    1e-9)


def test_without_vision_nothing_is_calibrated(put_scene):
    world, graph, samples = put_scene
    estimator = Estimator(world, graph, np.arange(world.nq)[world.robot_q["panda"]], use_vision=False)
    t, q_encoders, _, observations = samples[-1]
    estimate = estimator.update(t, _encoders(world, q_encoders), observations, [])
    assert estimate.calibration == {}
    np.testing.assert_array_equal(estimate.q_measured[world.robot_q["panda"]], _encoders(world, q_encoders))


def test_miscalibrated_pick_and_place_ends_on_its_goal_with_vs(real_plans, tmp_path):
    """Every joint of the Panda 0.015-0.02 rad off: the table tags make lift and put servoed, and the
    cube ends within a few millimetres of its goal; open loop it does not."""
    from taskc.control import compile_bundle, write_bundle
    from taskc.run.runner import RunOptions, run_bundle

    world, graph, plan = real_plans["panda_pick_place"]
    bundle = write_bundle(compile_bundle(plan, graph, world=world), tmp_path / "bundle")
    vs = run_bundle(bundle, RunOptions(vision="oracle", faults_file=FAULTS), tmp_path / "vs").report
    assert vs.success, vs.failure
    (cube,) = vs.objects
    assert cube.position_error_m < 3e-3 and cube.angle_error_rad < np.radians(2)
    assert [s.visual_servoing for s in vs.segments if s.kind in ("lift", "put")] == [True, True]
    no_vs = run_bundle(bundle, RunOptions(vision="oracle", faults_file=FAULTS, no_vs=True), tmp_path / "no_vs").report
    assert no_vs.objects[0].position_error_m > 3 * cube.position_error_m
