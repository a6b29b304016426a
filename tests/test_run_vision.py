"""Vision: tags rendered and detected where they are; the oracle's noise, dropout, latency."""

from __future__ import annotations

import math
import re
from pathlib import Path

import cv2
import numpy as np
import pinocchio as pin
import pybullet
import pytest
from run_scenes import looking_down, pregrasp

from taskc.run.sim import JointCommand, SimSettings, Simulation, SimulationError
from taskc.run.tags import (
    BLACK_BITS,
    DECAL_LIFT,
    IMAGE_BITS,
    PIXELS_PER_BIT,
    tag_image,
    tag_placements,
)
from taskc.run.vision import (
    OracleVision,
    RenderedVision,
    VisionNoise,
    _detector_square,
    pose_covariance,
    projection_matrix,
    view_matrix,
)
from taskc.spec.loader import load_spec_text
from taskc.world import build_world

ROOT = Path(__file__).resolve().parent.parent
PICK_PLACE = ROOT / "specs" / "panda_pick_place.yaml"
HPP_BOX = ROOT / "specs" / "hpp_panda_box.yaml"
BOX_FLIP = ROOT / "specs" / "dual_panda_box_flip.yaml"


def pick_place_text(side_tags: bool = False) -> str:
    """The example without the tags on its table: these tests look at the cube's tags alone,
    its top tag only unless ``side_tags`` (the four on its sides, ids 11-14, kept)."""
    text = PICK_PLACE.read_text()
    start = text.index("      tags:\n", text.index("    - name: table"))
    text = text[:start] + text[text.index("  contact_surfaces:", start):]
    if side_tags:
        return text
    lines = text.splitlines(keepends=True)
    return "".join(line for line in lines if not re.match(r"\s+- \{id: 1[1-4], ", line))


@pytest.fixture(scope="module")
def world():
    return build_world(load_spec_text(pick_place_text(), PICK_PLACE))


@pytest.fixture(scope="module")
def world_sides():
    return build_world(load_spec_text(pick_place_text(side_tags=True), PICK_PLACE))


def pose_error(measured: pin.SE3, true: pin.SE3) -> tuple[float, float]:
    """Position (m) and rotation angle (rad) of ``measured`` relative to ``true``."""
    relative = true.inverse() * measured
    return float(np.linalg.norm(measured.translation - true.translation)), float(
        np.linalg.norm(pin.log3(relative.rotation))
    )


def test_tag_image_is_the_official_layout():
    image = tag_image(0)
    bit = PIXELS_PER_BIT
    assert image.shape == (IMAGE_BITS * bit, IMAGE_BITS * bit)
    assert np.all(image[:bit] == 255) and np.all(image[:, -bit:] == 255)  # the quiet zone
    assert np.all(image[bit : 2 * bit, bit : (BLACK_BITS + 1) * bit] == 0)  # the black border
    assert not np.array_equal(image, tag_image(1))


def test_tags_are_placed_where_the_spec_puts_them(world):
    (placement,) = tag_placements(world.spec)
    assert (placement.tag_id, placement.size, placement.frame) == (0, 0.04, "cube/tag0")


@pytest.mark.parametrize(
    "configuration, tolerance",
    [
        (
            lambda w: pregrasp(w, 0.075),
            2e-3,
        ),  # the pregrasp: the tag about 13 cm ahead, low in the image
        (lambda w: looking_down(w, 0.3, 0.5), 4e-3),
    ],
    ids=["pregrasp", "above-0.3m"],
)
def test_rendered_tag_is_detected_at_its_true_pose(world, configuration, tolerance):
    with Simulation(world) as sim:
        sim.reset(configuration(world))
        vision = RenderedVision(sim)
        (camera,) = vision.cameras
        image = vision.render(camera)
        assert image.shape == (480, 640) and image.dtype == np.uint8
        (detection,) = vision.detect(camera, image)
        tag_id, T_camera_tag = detection
        position, angle = pose_error(T_camera_tag, vision.true_tag_pose(camera, 0))
        assert tag_id == 0 and position < tolerance and angle < 0.05, (position, angle)


def test_cropped_rendering_gives_the_full_image_detections(world):
    with Simulation(world) as sim:
        sim.reset(pregrasp(world, 0.075))
        vision = RenderedVision(sim)
        (camera,) = vision.cameras
        full = vision.render(camera)
        window = vision.tag_window(camera)
        assert window.width * window.height < 0.3 * full.size
        cropped = vision.render(camera, window)
        same_place = full[
            window.y0 : window.y0 + window.height, window.x0 : window.x0 + window.width
        ]
        assert cropped.shape == same_place.shape and np.mean(cropped != same_place) < 1e-3
        ((tag, T_full),), ((tag_cropped, T_cropped),) = (
            vision.detect(camera, full),
            vision.detect(camera, cropped, window),
        )
        assert tag == tag_cropped == 0
        assert pose_error(T_cropped, T_full)[0] < 1e-4  # a few edge pixels differ: microns
        cube = sim.object_poses()["cube"]  # moved 1 m sideways: out of the camera's view
        sim.set_object_pose("cube", pin.SE3(cube.rotation, cube.translation + [0.0, 1.0, 0.0]))
        assert vision.tag_window(camera) is None and vision.update() == []


def test_off_centre_principal_point_is_rendered_where_the_intrinsics_say():
    text = pick_place_text().replace("cx: 320.5, cy: 239.5", "cx: 290.0, cy: 270.0")
    world = build_world(load_spec_text(text, PICK_PLACE))
    with Simulation(world) as sim:
        sim.reset(looking_down(world, 0.3, 0.0))
        vision = RenderedVision(sim, max_ambiguity=1.0)  # a head-on view: keep it even if ambiguous
        (camera,) = vision.cameras
        (detection,) = vision.detect(camera, vision.render(camera))
        position, _ = pose_error(detection[1], vision.true_tag_pose(camera, 0))
        assert position < 4e-3


def test_an_ambiguous_far_head_on_view_is_dropped(world):
    """With the ambiguity rule on (``max_ambiguity=0.2``): from 0.5 m straight above, both IPPE
    poses fit the corners alike and differ by more than 5 deg, so the detection is dropped; the
    pregrasp's oblique view is not ambiguous."""
    with Simulation(world) as sim:
        vision = RenderedVision(sim, max_ambiguity=0.2)
        (camera,) = vision.cameras
        sim.reset(looking_down(world, 0.5, 0.5))
        image = vision.render(camera)
        assert vision.detect(camera, image) == []
        vision.max_ambiguity = 1.0  # the rule off (the default): the same corners give a pose
        assert [tag for tag, _ in vision.detect(camera, image)] == [0]
        vision.max_ambiguity = 0.2
        sim.reset(pregrasp(world, 0.075))
        ((tag, T_camera_tag),) = vision.detect(camera, vision.render(camera))
        assert tag == 0 and pose_error(T_camera_tag, vision.true_tag_pose(camera, 0))[1] < math.radians(1)


def test_oracle_and_rendering_agree_on_visibility(world):
    with Simulation(world) as sim:
        rendered, oracle = RenderedVision(sim), OracleVision(sim)
        (camera,) = rendered.cameras
        for configuration, beside in (
            (pregrasp(world, 0.075), 0.0),
            (looking_down(world, 0.3, 0.0), 0.0),
            (looking_down(world, 0.3, 0.0), 1.0),
        ):
            sim.reset(configuration)
            cube = sim.object_poses()["cube"]  # moved 1 m sideways: out of the image
            sim.set_object_pose(
                "cube", pin.SE3(cube.rotation, cube.translation + [0.0, beside, 0.0])
            )
            seen = [tag for tag, _ in rendered.detect(camera, rendered.render(camera))]
            assert [tag for tag, _ in oracle.observe(camera)] == seen == ([] if beside else [0])


def test_the_wrist_camera_sees_its_hand_and_not_through_it(world):
    """Nothing of the hand lies within the near plane: the held cube's top, under the hand, is
    hidden from both (the camera once sat beside the hand and saw through it, its near plane
    clipping the hand away)."""
    q = world.initial_configuration()
    T_handle_cube = world.frame_pose(q, "cube/top_x").actInv(world.object_pose(q, "cube"))
    with Simulation(world, SimSettings(grasp_mode="fixed")) as sim:
        sim.set_object_pose("cube", sim.frame_pose("panda/gripper") * T_handle_cube)
        sim.attach("panda/gripper", "cube")
        rendered, oracle = RenderedVision(sim), OracleVision(sim)
        (camera,) = oracle.cameras
        hand = sim.anchors[camera.frame]
        _, _, _, _, segmentation = pybullet.getCameraImage(
            640, 480, view_matrix(rendered.camera_pose(camera)), projection_matrix(camera.spec),
            renderer=pybullet.ER_TINY_RENDERER, physicsClientId=sim.client,
            flags=pybullet.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX,
        )
        segmentation = np.asarray(segmentation).reshape(480, 640)
        hand_pixels = segmentation == hand.body + ((hand.link + 1) << 24)
        assert hand_pixels[:100].mean() > 0.9  # the hand fills the top of the image
        assert rendered.observe(camera) == [] and oracle.observe(camera) == []


@pytest.mark.parametrize("handle, side_tag", [("top_x", 11), ("top_y", 12)])
@pytest.mark.parametrize("slip_m", [-0.015, 0.0, 0.015])  # along the pads; + towards the lens
@pytest.mark.parametrize("turn_deg", [-10.0, 10.0])  # about the pads' normal
def test_both_see_the_side_of_the_cube_held_after_a_slip(world_sides, handle, side_tag, slip_m, turn_deg):
    """The cube's side facing the camera is seen past the hand, after the campaign's largest
    slips, by the detector at its true pose and by the oracle; the oracle sees no tag that the
    detector does not (at +1.5 cm the detector also finds the top one along the hand's edge,
    which the hand's collision hull, wider than its shape there, hides from the oracle)."""
    world = world_sides
    q = world.initial_configuration()
    T_handle_cube = world.frame_pose(q, f"cube/{handle}").actInv(world.object_pose(q, "cube"))
    slip = pin.SE3(pin.exp3(np.array([0.0, math.radians(turn_deg), 0.0])), np.array([slip_m, 0.0, 0.0]))
    with Simulation(world, SimSettings(grasp_mode="fixed")) as sim:
        sim.set_object_pose("cube", sim.frame_pose("panda/gripper") * slip * T_handle_cube)
        sim.attach("panda/gripper", "cube")
        rendered, oracle = RenderedVision(sim), OracleVision(sim)
        (camera,) = oracle.cameras
        detected = dict(rendered.observe(camera))
        seen = {tag for tag, _ in oracle.observe(camera)}
        assert side_tag in detected and side_tag in seen and seen <= set(detected)
        position, angle = pose_error(detected[side_tag], oracle.true_tag_pose(camera, side_tag))
        assert position < 2e-3 and angle < math.radians(1.5), (position, angle)


def test_oracle_does_not_see_a_tag_turned_away(world):
    with Simulation(world) as sim:
        sim.reset(looking_down(world, 0.3, 0.0))
        oracle = OracleVision(sim)
        (camera,) = oracle.cameras
        assert [tag for tag, _ in oracle.observe(camera)] == [0]
        cube = sim.object_poses()["cube"]
        sim.set_object_pose(
            "cube", pin.SE3(pin.rpy.rpyToMatrix(math.pi, 0.0, 0.0), cube.translation)
        )
        assert oracle.observe(camera) == []


def test_rendering_with_no_tag_facing_the_camera_sees_nothing(world):
    """The cube turned over, its only tag faces the table: no window to render, no detection."""
    with Simulation(world) as sim:
        sim.reset(looking_down(world, 0.3, 0.0))
        cube = sim.object_poses()["cube"]
        sim.set_object_pose("cube", pin.SE3(pin.rpy.rpyToMatrix(math.pi, 0.0, 0.0), cube.translation))
        vision = RenderedVision(sim)
        (camera,) = vision.cameras
        assert vision.tag_window(camera) is None and vision.update() == []


def test_a_tag_under_the_table_is_hidden_from_both(world):
    with Simulation(world) as sim:
        sim.reset(looking_down(world, 0.3, 0.0))
        rendered, oracle = RenderedVision(sim), OracleVision(sim)
        (camera,) = oracle.cameras
        cube = sim.object_poses()["cube"]
        sim.set_object_pose("cube", pin.SE3(cube.rotation, cube.translation - [0.0, 0.0, 0.12]))
        T_camera_tag = oracle.true_tag_pose(camera, 0)
        assert oracle.visible(camera, oracle.camera_pose(camera), T_camera_tag, 0.04) is False
        assert rendered.detect(camera, rendered.render(camera)) == []


GRIPPER_TAG = (
    "        tags: [{id: 7, size: 0.03, pose: {position: [0, 0.04, -0.06], rpy: [1.5708, 0, 0]}}]\n"
)
BODIES = "bodies: [panda_hand, panda_leftfinger, panda_rightfinger]\n"


def test_gripper_tag_decal_follows_the_hand():
    text = pick_place_text().replace(BODIES, BODIES + GRIPPER_TAG, 1)
    world = build_world(load_spec_text(text, PICK_PLACE))
    rng = np.random.default_rng(2)
    with Simulation(world) as sim:
        vision = RenderedVision(sim)
        decals = vision.decals
        (decal,) = [b for p, b in zip(decals.placements, decals.bodies, strict=False) if p.tag_id == 7]
        for _ in range(3):
            q = world.random_configuration(rng)
            sim.reset(q)
            vision.decals.place(sim.frame_pose)
            position, _ = pybullet.getBasePositionAndOrientation(decal, physicsClientId=sim.client)
            lift = pin.SE3(np.eye(3), np.array([0.0, 0.0, DECAL_LIFT]))
            expected = world.frame_pose(q, "panda/gripper/tag7") * lift
            assert np.allclose(position, expected.translation, atol=1e-5)


def test_environment_tags_are_detected_where_the_spec_puts_them():
    world = build_world(BOX_FLIP)
    assert {p.frame for p in tag_placements(world.spec)} >= {"env/table/tag20", "env/table/tag21"}
    with Simulation(world) as sim:
        vision = RenderedVision(sim)
        camera = vision.cameras[0]  # the left arm's, seeing the table's tag 21 at the start
        found = dict(vision.detect(camera, vision.render(camera)))
        position, angle = pose_error(found[21], vision.true_tag_pose(camera, 21))
        assert position < 5e-3 and angle < 0.05


def run_oracle(world, noise: VisionNoise, seconds: float):
    """Observations of a still scene over ``seconds`` and the true pose when each was taken."""
    with Simulation(world) as sim:
        q = looking_down(world, 0.3, 0.0)
        sim.reset(q)
        command = JointCommand(q[:7], np.zeros(7))
        oracle = OracleVision(sim, noise)
        (camera,) = oracle.cameras
        observations, truths = [], {}
        while sim.time < seconds:
            sim.apply(command)
            sim.step(0.01)
            truths[round(sim.time, 6)] = oracle.true_tag_pose(camera, 0)
            observations += oracle.update()
        return observations, [truths[round(o.t, 6)] for o in observations], camera.spec.rate_hz


def errors_in_camera_axes(observations, truths) -> tuple[np.ndarray, np.ndarray]:
    positions = np.array(
        [o.T_camera_tag.translation - t.translation for o, t in zip(observations, truths, strict=False)]
    )
    rotations = np.array(
        [pin.log3(o.T_camera_tag.rotation @ t.rotation.T) for o, t in zip(observations, truths, strict=False)]
    )
    return positions, rotations


def test_oracle_white_noise_has_the_set_spread(world):
    noise = VisionNoise(position_sigma_m=0.002, angle_sigma_rad=0.02, seed=4)
    observations, truths, rate = run_oracle(world, noise, 20.0)
    assert len(observations) == pytest.approx(20.0 * rate, abs=2)
    positions, rotations = errors_in_camera_axes(observations, truths)
    assert np.all(np.abs(positions.mean(axis=0)) < 3 * 0.002 / math.sqrt(len(positions)))
    assert positions.std(axis=0) == pytest.approx([0.002] * 3, rel=0.12)
    rms_angle = math.sqrt(np.mean(np.sum(rotations**2, axis=1)))
    assert rms_angle == pytest.approx(0.02, rel=0.12)
    lag_one = np.corrcoef(positions[:-1, 0], positions[1:, 0])[0, 1]
    assert abs(lag_one) < 0.15  # white: no memory between images


def test_oracle_bias_drifts_slowly_with_its_time_constant(world):
    noise = VisionNoise(
        bias_position_sigma_m=0.003, bias_time_s=0.25, bias_position_m=(0.0, 0.0, 0.01), seed=5
    )
    observations, truths, rate = run_oracle(world, noise, 20.0)
    positions, _ = errors_in_camera_axes(observations, truths)
    lag_one = np.mean([np.corrcoef(positions[:-1, k], positions[1:, k])[0, 1] for k in range(3)])
    assert lag_one == pytest.approx(math.exp(-1.0 / (rate * 0.25)), abs=0.06)
    assert positions[:, :2].std() == pytest.approx(0.003, rel=0.35)
    assert positions[:, 2].mean() == pytest.approx(0.01, abs=0.003)  # the constant bias


def test_oracle_depth_noise_grows_with_the_square_of_the_distance(world):
    observations, truths, _ = run_oracle(world, VisionNoise(depth_px=0.5, seed=7), 10.0)
    positions, _ = errors_in_camera_axes(observations, truths)
    depth, fx = truths[0].translation[2], world.spec.robots[0].camera.intrinsics.fx
    expected = 0.5 * depth**2 / (fx * 0.04)  # depth_px z² / (fx s)
    assert positions[:, 2].std() == pytest.approx(expected, rel=0.15)
    assert np.all(np.abs(positions[:, :2]) < 1e-9)  # along the optical axis only


def test_oracle_dropout_rate_is_as_set(world):
    observations, _, rate = run_oracle(world, VisionNoise(dropout=0.3, seed=6), 20.0)
    assert 1.0 - len(observations) / (20.0 * rate) == pytest.approx(0.3, abs=0.06)


def test_oracle_latency_delays_publication(world):
    with Simulation(world) as sim:
        sim.reset(looking_down(world, 0.3, 0.0))
        oracle = OracleVision(sim, VisionNoise(latency_s=0.1))
        delays = []
        while sim.time < 1.0:
            sim.step(0.002)
            delays += [sim.time - o.t for o in oracle.update()]
        assert len(delays) >= 25 and all(0.1 - 1e-9 <= d < 0.1 + 0.002 + 1e-9 for d in delays)


def test_same_seed_same_observations(world):
    noise = VisionNoise(position_sigma_m=0.001, dropout=0.2, seed=8)
    first, _, _ = run_oracle(world, noise, 1.0)
    again, _, _ = run_oracle(world, noise, 1.0)
    other, _, _ = run_oracle(world, VisionNoise(position_sigma_m=0.001, dropout=0.2, seed=9), 1.0)
    assert [(o.t, o.T_camera_tag.translation.tolist()) for o in first] == [
        (o.t, o.T_camera_tag.translation.tolist()) for o in again
    ]
    assert [o.T_camera_tag.translation.tolist() for o in first] != [
        o.T_camera_tag.translation.tolist() for o in other
    ]


def test_camera_less_spec_cannot_render():
    with (
        Simulation(build_world(HPP_BOX)) as sim,
        pytest.raises(SimulationError, match="has no camera"),
    ):
        RenderedVision(sim)


def test_noise_settings_are_checked():
    with pytest.raises(SimulationError, match="dropout is a probability"):
        VisionNoise(dropout=1.5)
    with pytest.raises(SimulationError, match="position_sigma_m must be >= 0"):
        VisionNoise(position_sigma_m=-1.0)


# The box flip's left arm near its first configuration (offsets from the spec's initial joints, rad):
# its camera sees table tags 21 and 22 from 0.55-0.6 m, 40 px wide, 10-25 deg off head-on, where
# one tag's IPPE fit picks the mirrored pose (23.5 deg and 23.6 deg off, found by a search over
# such offsets); campaign trials 1 and 3 began with such an image and its camera pose, 38-41 mm off,
# locked the joint calibration for the whole run.
@pytest.mark.parametrize(
    "offsets",
    [[0.01, -0.03, -0.05, 0.05, 0.0, -0.02, 0.0], [-0.01, -0.02, 0.01, 0.02, 0.02, 0.06, 0.01]],
)
def test_tags_of_one_body_are_solved_together(offsets):
    """The table's tags seen in one image give one pose: the camera pose it measures (what the
    joint calibration reads) is within 12 mm / 1 deg (measured 4.0 and 9.2 mm, 0.4 and 0.9 deg),
    where tag 21 alone put it 24 cm / 23.5 deg off."""
    world = build_world(BOX_FLIP)
    q = world.initial_configuration()
    q[:7] += offsets
    with Simulation(world) as sim:
        sim.reset(q)
        alone, together = RenderedVision(sim, joint_pnp=False), RenderedVision(sim)
        camera = together.cameras[0]
        assert camera.frame == "left/wrist_camera"
        image = together.render(camera)
        T_world_camera = together.camera_pose(camera)

        def camera_errors(vision):
            found = {tag: T for tag, T in vision.detect(camera, image) if tag >= 20}
            assert sorted(found) == [21, 22]
            return [
                pose_error(sim.frame_pose(f"env/table/tag{tag}") * T.inverse(), T_world_camera)
                for tag, T in found.items()
            ]

        errors_alone, errors_together = camera_errors(alone), camera_errors(together)
        print("camera pose errors (m, rad), tags alone:", errors_alone, "together:", errors_together)
        assert max(angle for _, angle in errors_alone) > math.radians(10)
        for position, angle in errors_together:
            assert position < 0.012 and angle < math.radians(1), (position, angle)


def test_pose_covariance_is_the_spread_of_fits_to_noisy_corners():
    """``pose_covariance``'s ``σ² (JᵀJ)⁻¹``, in the convention the calibration reads (``ξ`` in
    ``T_fit = exp(ξ) · T_true``, camera axes), against 400 Levenberg-Marquardt fits of a 4 cm
    tag 0.6 m away, 20 deg off head-on (a table tag of the box flip), to corners moved by
    0.5 px of white noise: the predicted standard deviations are within 15 % of the measured
    ones (measured within 7 %: 3.2 deg of tilt, 3.4 cm of position with it)."""
    K = np.array([[600.0, 0.0, 320.5], [0.0, 600.0, 239.5], [0.0, 0.0, 1.0]])
    square = _detector_square(0.04)
    T_true = pin.SE3(pin.exp3(np.array([math.radians(20), 0.0, 0.0])), np.array([0.05, -0.03, 0.6]))
    points = square @ T_true.rotation.T + T_true.translation
    pixels = points @ K.T
    pixels = pixels[:, :2] / pixels[:, 2:]
    rng = np.random.default_rng(3)
    rvec0, tvec0 = cv2.Rodrigues(T_true.rotation)[0], T_true.translation.reshape(3, 1)
    errors = []
    for _ in range(400):
        noisy = pixels + 0.5 * rng.standard_normal(pixels.shape)
        rvec, tvec = cv2.solvePnPRefineLM(square, noisy, K, None, rvec0.copy(), tvec0.copy())
        T_fit = pin.SE3(cv2.Rodrigues(rvec)[0], tvec.reshape(3))
        errors.append(pin.log6(T_fit * T_true.inverse()).vector)
    measured = np.std(errors, axis=0)
    predicted = np.sqrt(np.diag(pose_covariance(points, K, 0.5)))
    assert predicted[3] > math.radians(1) and predicted[1] > 0.01  # tilt about x, its lever arm
    np.testing.assert_allclose(measured, predicted, rtol=0.15)
