"""The faults file: the runtime issue's example as is, every type, errors, cross-checks."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from ruamel.yaml import YAML

from taskc.cli.spec_commands import generated_schemas
from taskc.errors import SpecError
from taskc.run.faults import (
    FAULTS_SCHEMA_FILENAME,
    CameraExtrinsicError,
    Drop,
    FaultNames,
    FrictionChange,
    JointOffset,
    ObjectPoseError,
    Slip,
    VisionDropout,
    VisionLatency,
    VisionNoise,
    check_faults_against,
    faults_schema_text,
    load_faults,
    load_faults_text,
)
from taskc.spec.loader import load_spec

ROOT = Path(__file__).resolve().parent.parent
PICK_PLACE = ROOT / "specs" / "panda_pick_place.yaml"
BOX_FLIP = ROOT / "specs" / "dual_panda_box_flip.yaml"
#: Segment kinds of the pick-and-place plan (seed 0):
#: approach, grasp, lift, transport, put, release, retreat.
PICK_PLACE_KINDS = ["other", "grasp", "lift", "other", "put", "release", "other"]

EXAMPLE = """\
version: 1
faults:
  - {type: object_pose_error, object: cube, offset_m: [0.015, 0.0, 0.0], rotation_deg: [0.0, 0.0, 10.0]}
"""

EVERY_TYPE = """\
version: 1
faults:
  - {type: object_pose_error, object: cube, offset_m: [0.015, 0.0, 0.0], rotation_deg: [0.0, 0.0, 10.0]}
  - {type: slip, object: cube, after: first_grasp, offset_m: [0.01, 0, 0], rotation_deg: [0, 0, 8]}
  - {type: joint_offset, joint: panda_joint2, offset_rad: 0.01}
  - {type: camera_extrinsic_error, camera: panda/wrist_camera, offset_m: [0.002, 0, 0],
     rotation_deg: [1, 0, 0]}
  - {type: vision_noise, position_m: 0.001, angle_deg: 0.5, bias_position_m: [0, 0, 0.002], seed: 3}
  - {type: vision_latency, latency_s: 0.033}
  - {type: vision_dropout, probability: 0.5, from_s: 2.0, to_s: 3.0, seed: 7}
  - {type: friction_change, object: cube, lateral_friction_factor: 0.5}
  - {type: drop, object: cube, segment: 3, at_fraction: 0.5}
"""


def _errors(text: str) -> list[str]:
    with pytest.raises(SpecError) as caught:
        load_faults_text(text, "faults.yaml")
    return [issue.format() for issue in caught.value.issues]


def test_the_runtime_issue_example_is_accepted_as_is(tmp_path):
    path = tmp_path / "faults.yaml"
    path.write_text(EXAMPLE)
    (fault,) = load_faults(path).faults
    assert isinstance(fault, ObjectPoseError)
    assert (fault.object, fault.offset_m, fault.rotation_deg, fault.seed) == (
        "cube",
        [0.015, 0, 0],
        [0, 0, 10],
        None,
    )


def test_object_pose_error_displaces_along_world_axes_and_turns_about_the_object_origin():
    (fault,) = load_faults_text(EXAMPLE, "f.yaml").faults
    yaw = np.radians(30.0)
    rotation = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    position, turned = fault.apply(np.array([0.5, 0.1, 0.2]), rotation)
    assert np.allclose(position, [0.515, 0.1, 0.2])
    expected = np.radians(40.0)  # 30 deg + 10 deg about world z
    assert np.allclose(
        turned[:2, :2],
        [[np.cos(expected), -np.sin(expected)], [np.sin(expected), np.cos(expected)]],
    )


def test_rotation_deg_is_roll_pitch_yaw_like_the_spec_rpy():
    fault = ObjectPoseError(type="object_pose_error", object="cube", rotation_deg=[90.0, 0.0, 90.0])
    # R = Rz(90) Rx(90): x -> y, y -> z, z -> x
    assert np.allclose(fault.rotation(), [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-12)


def test_camera_extrinsic_error_is_in_the_camera_frame():
    fault = CameraExtrinsicError(
        type="camera_extrinsic_error",
        camera="c",
        offset_m=[0.0, 0.0, 0.01],
        rotation_deg=[0.0, 0.0, 90.0],
    )
    model = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # camera z along link -y
    position, rotation = fault.apply(np.zeros(3), model)
    assert np.allclose(position, [0, -0.01, 0])  # 1 cm along the camera's own z (optical axis)
    assert np.allclose(rotation, model @ fault.rotation())


def test_vision_noise_adds_its_bias_and_draws_with_the_given_standard_deviations():
    biased = VisionNoise(
        type="vision_noise", bias_position_m=[0.0, 0.0, 0.002], bias_rotation_deg=[0.0, 0.0, 1.0]
    )
    position, rotation = biased.perturb(
        np.array([0.1, 0.0, 0.5]), np.eye(3), np.random.default_rng(0)
    )
    assert np.allclose(position, [0.1, 0.0, 0.502]) and np.allclose(rotation, biased_rotation())
    noisy = VisionNoise(type="vision_noise", position_m=0.001, angle_deg=0.5)
    rng = np.random.default_rng(1)
    draws = [noisy.perturb(np.zeros(3), np.eye(3), rng) for _ in range(4000)]
    offsets = np.array([p for p, _ in draws])
    angles = np.degrees([np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1)) for _, r in draws])
    assert np.allclose(offsets.std(axis=0), 0.001, rtol=0.05) and np.allclose(
        offsets.mean(axis=0), 0, atol=1e-4
    )
    assert abs(np.sqrt(np.mean(angles**2)) - 0.5) < 0.025  # |N(0, 0.5 deg)|: RMS 0.5 deg
    again = VisionNoise(type="vision_noise", position_m=0.001, angle_deg=0.5)
    assert np.array_equal(
        again.perturb(np.zeros(3), np.eye(3), np.random.default_rng(1))[0], offsets[0]
    )


def biased_rotation() -> np.ndarray:
    angle = np.radians(1.0)
    return np.array(
        [[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]]
    )


def test_every_fault_type_loads_with_its_values():
    faults = load_faults_text(EVERY_TYPE, "f.yaml").faults
    assert [type(f) for f in faults] == [
        ObjectPoseError,
        Slip,
        JointOffset,
        CameraExtrinsicError,
        VisionNoise,
        VisionLatency,
        VisionDropout,
        FrictionChange,
        Drop,
    ]
    slip, joint, camera, noise, latency, dropout, friction, drop = faults[1:]
    assert slip.after == "first_grasp" and slip.rotation_deg == [0, 0, 8]
    assert joint.offset_rad == 0.01 and camera.camera == "panda/wrist_camera"
    assert (
        noise.bias_position_m == [0, 0, 0.002]
        and noise.bias_rotation_deg == [0, 0, 0]
        and noise.seed == 3
    )
    assert noise.camera is None and latency.latency_s == 0.033
    assert (dropout.probability, dropout.from_s, dropout.to_s, dropout.segment) == (
        0.5,
        2.0,
        3.0,
        None,
    )
    assert (
        friction.object == "cube"
        and friction.surface is None
        and friction.lateral_friction_factor == 0.5
    )
    assert (drop.object, drop.segment, drop.at_fraction) == ("cube", 3, 0.5)


def test_the_recovery_issue_drop_form_is_accepted_as_is():
    (drop,) = load_faults_text(
        "version: 1\nfaults:\n  - {type: drop, object: cube, segment: 3, at_fraction: 0.5}\n",
        "f.yaml",
    ).faults
    assert isinstance(drop, Drop)


def test_faults_are_immutable():
    (fault,) = load_faults_text(EXAMPLE, "f.yaml").faults
    with pytest.raises(Exception, match="frozen"):
        fault.object = "box"


def test_a_wrong_key_names_file_line_column_and_the_right_key():
    text = EXAMPLE.replace("offset_m", "offest_m")
    assert _errors(text) == [
        (
            "faults.yaml:3:45: error: faults[0].offest_m: unknown key `offest_m` "
            "(did you mean `offset_m`?)"
        )
    ]


def test_an_unknown_type_lists_the_valid_ones():
    (error,) = _errors("version: 1\nfaults:\n  - {type: slipp, object: cube}\n")
    assert error.startswith(
        "faults.yaml:3:12: error: faults[0].type: unknown type `slipp` (did you mean `slip`?"
    )
    for name in (
        "object_pose_error",
        "slip",
        "joint_offset",
        "camera_extrinsic_error",
        "vision_noise",
        "vision_latency",
        "vision_dropout",
        "friction_change",
        "drop",
    ):
        assert name in error


@pytest.mark.parametrize(
    "fault, expected",
    [
        (
            "{type: object_pose_error, object: cube, offset_m: [0.015, 0.0]}",
            "faults[0].offset_m: expected at least 3 items, got 2 (a 3-vector [x, y, z] in metres)",
        ),
        (
            "{type: object_pose_error, object: cube, rotation_deg: [0, 0, 10, 0]}",
            (
                "faults[0].rotation_deg: expected at most 3 items, got 4 "
                "([roll, pitch, yaw] in degrees)"
            ),
        ),
        (
            "{type: object_pose_error, object: cube, offset_m: [0.01, '0', 0]}",
            "faults[0].offset_m[1]: expected a number, got '0'",
        ),
        (
            "{type: joint_offset, joint: panda_joint1, offset_rad: true}",
            "faults[0].offset_rad: expected a number, got true",
        ),
        (
            "{type: object_pose_error, object: 3}",
            "faults[0].object: expected text, got 3 (quote the value)",
        ),
        ("{type: vision_latency, latency_s: -0.1}", "faults[0].latency_s: must be >= 0, got -0.1"),
        (
            "{type: vision_dropout, probability: 1.5}",
            "faults[0].probability: must be <= 1, got 1.5",
        ),
        (
            "{type: vision_noise, position_m: .nan}",
            "faults[0].position_m: expected a finite number, got nan",
        ),
        (
            "{type: vision_latency}",
            "faults[0].latency_s: missing required key `latency_s` (add `latency_s:`)",
        ),
        (
            "{type: slip, object: cube, after: firstgrasp}",
            (
                "faults[0].after: expected a grasp segment's index "
                "(an integer >= 0) or `first_grasp`, "
                "got 'firstgrasp'"
            ),
        ),
        (
            "{type: slip, object: cube, after: -1}",
            (
                "faults[0].after: expected a grasp segment's index "
                "(an integer >= 0) or `first_grasp`, "
                "got -1"
            ),
        ),
        (
            "{type: drop, object: cube, segment: 2.0}",
            "faults[0].segment: expected an integer, got 2.0",
        ),
        (
            "{type: vision_dropout, probability: 0.5, segment: 1, from_s: 1.0}",
            "faults[0]: give either a time window (`from_s`, `to_s`) or a `segment`, not both",
        ),
        (
            "{type: vision_dropout, probability: 0.5, from_s: 2.0, to_s: 1.0}",
            "faults[0]: the window ends (to_s 1) before it starts (from_s 2)",
        ),
        (
            "{type: friction_change, lateral_friction_factor: 0.5}",
            "faults[0]: give exactly one of `object` or `surface`",
        ),
        ("{object: cube}", "faults[0]: missing key `type` (one of: object_pose_error, slip,"),
        (
            "{type: object_pose_error, object: cube, seed: -2}",
            "faults[0].seed: must be >= 0, got -2",
        ),
    ],
)
def test_wrong_types_lengths_and_values_are_positioned(fault, expected):
    (error,) = _errors(f"version: 1\nfaults:\n  - {fault}\n")
    assert error.startswith("faults.yaml:3:") and expected in error


def test_every_error_of_a_file_is_reported_at_once():
    errors = _errors(
        "version: 1\nfaults:\n  - {type: slipp}\n  - {type: drop, object: cube}\n"
        "  - {type: vision_latency, latency_s: 0.1, extra: 1}\n"
    )
    assert [e.split(": error: ")[0] for e in errors] == [
        "faults.yaml:3:12",
        "faults.yaml:4:5",
        "faults.yaml:5:44",
    ]


@pytest.mark.parametrize(
    "text, expected",
    [
        ("faults: []\n", "faults.yaml:1:1: error: version: missing required key `version`"),
        ("version: 2\nfaults: []\n", "faults.yaml:1:10: error: version: expected 1, got 2"),
        (
            "- {type: drop}\n",
            (
                "faults.yaml:1:1: error: a faults file must be a mapping (`version:`, `faults:`), "
                "got a list"
            ),
        ),
        ("# nothing\n", "faults.yaml:1:1: error: the file is empty (for example `version: 1`"),
        (
            "version: 1\nfaults: {type: drop}\n",
            "faults.yaml:2:9: error: faults: expected a list, got a mapping",
        ),
        (
            "version: 1\nfaults:\n  - {type: drop, object: cube, segment: 1, segment: 2}\n",
            (
                "faults.yaml:3:44: error: faults[0].segment: duplicate key `segment` "
                "(first given at line 3)"
            ),
        ),
    ],
)
def test_file_level_mistakes(text, expected):
    assert any(e.startswith(expected) for e in _errors(text)), _errors(text)


def test_two_faults_of_one_type_on_one_target_are_refused():
    (error,) = _errors(
        EXAMPLE + "  - {type: friction_change, object: cube, lateral_friction_factor: 2}\n"
        "  - {type: object_pose_error, object: cube, offset_m: [0, 0.01, 0]}\n"
    )
    assert error == (
        "faults.yaml:5:5: error: faults[2]: a second `object_pose_error` fault on object `cube` "
        "(fault 0 (line 3) already sets it; keep one)"
    )


def test_reading_a_missing_file_or_a_directory(tmp_path):
    with pytest.raises(SpecError, match="file not found"):
        load_faults(tmp_path / "absent.yaml")
    with pytest.raises(SpecError, match="is a directory, not a faults file"):
        load_faults(tmp_path)


# --------------------------------------------------------------------------- cross-checks


def _cross(text: str, spec: Path = PICK_PLACE, kinds=PICK_PLACE_KINDS) -> list[str]:
    document = load_faults_text("version: 1\nfaults:\n" + text, "faults.yaml")
    return [issue.format() for issue in check_faults_against(document, load_spec(spec), kinds)]


def test_every_type_passes_the_cross_check_on_the_pick_and_place():
    assert _cross(EVERY_TYPE.split("faults:\n", 1)[1]) == []


def test_a_world_serves_as_well_as_a_spec(pick_place_world):
    document = load_faults_text(EXAMPLE.replace("cube", "cub"), "faults.yaml")
    (issue,) = check_faults_against(document, pick_place_world)
    assert issue.format() == (
        "faults.yaml:3:39: error: faults[0].object: no object `cub` in the spec "
        "(did you mean `cube`? objects: cube)"
    )


@pytest.mark.parametrize(
    "fault, expected",
    [
        (
            "{type: slip, object: cube, after: 2}",
            "faults[0].after: segment 2 is a lift, not a grasp (grasp segments: 1)",
        ),
        (
            "{type: slip, object: cube, after: 9}",
            "faults[0].after: no segment 9 (the plan has 7 segments (0 to 6))",
        ),
        (
            "{type: drop, object: cube, segment: 7}",
            "faults[0].segment: no segment 7 (the plan has 7 segments",
        ),
        ("{type: vision_dropout, probability: 1, segment: 12}", "faults[0].segment: no segment 12"),
        (
            "{type: joint_offset, joint: panda_joint9, offset_rad: 0.1}",
            (
                "faults[0].joint: no joint `panda_joint9` in the spec "
                "(did you mean `panda_joint7`? joints: panda/panda_"
            ),
        ),
        (
            "{type: joint_offset, joint: panda/panda_finger_joint1, offset_rad: 0.1}",
            (
                "faults[0].joint: joint `panda/panda_finger_joint1` is prismatic "
                "(offset_rad applies to revolute and continuous joints)"
            ),
        ),
        (
            "{type: camera_extrinsic_error, camera: camera, offset_m: [0, 0, 0.01]}",
            (
                "faults[0].camera: no camera `camera` in the spec "
                "(did you mean `wrist_camera`? cameras: panda/wrist_camera)"
            ),
        ),
        (
            "{type: vision_noise, camera: panda/wrist_cam, position_m: 0.001}",
            (
                "faults[0].camera: no camera `panda/wrist_cam` in the spec "
                "(did you mean `panda/wrist_camera`?"
            ),
        ),
        (
            "{type: friction_change, surface: env/table, lateral_friction_factor: 0.5}",
            "faults[0].surface: no surface `env/table` in the spec (did you mean `env/table_top`?",
        ),
    ],
)
def test_cross_check_names_unknown_things_at_their_line(fault, expected):
    (error,) = _cross(f"  - {fault}\n")
    assert error.startswith("faults.yaml:3:") and expected in error, error


def test_short_and_scoped_names_both_resolve():
    assert (
        _cross(
            "  - {type: joint_offset, joint: panda/panda_joint1, offset_rad: 0.1}\n"
            "  - {type: camera_extrinsic_error, camera: wrist_camera}\n"
            "  - {type: friction_change, surface: table_top, lateral_friction_factor: 2}\n"
        )
        == []
    )


def test_the_runtime_resolves_short_names_to_scoped_ones(pick_place_world):
    names = FaultNames.of(pick_place_world)
    assert names.resolve("joint", "panda_joint2") == "panda/panda_joint2"
    assert names.resolve("camera", "wrist_camera") == "panda/wrist_camera"
    assert names.resolve("surface", "env/table_top") == "env/table_top"
    assert names.resolve("object", "cub") is None
    assert FaultNames.of(load_spec(BOX_FLIP)).resolve("joint", "panda_joint2") is None  # two robots


def test_short_names_shared_by_two_robots_are_ambiguous():
    errors = _cross(
        "  - {type: joint_offset, joint: panda_joint1, offset_rad: 0.1}\n"
        "  - {type: vision_latency, camera: wrist_camera, latency_s: 0.05}\n"
        "  - {type: vision_noise, camera: right/wrist_camera, position_m: 0.001}\n",
        spec=BOX_FLIP,
    )
    assert errors == [
        (
            "faults.yaml:3:33: error: faults[0].joint: joint `panda_joint1` is ambiguous "
            "(write one of `left/panda_joint1`, `right/panda_joint1`)"
        ),
        (
            "faults.yaml:4:36: error: faults[1].camera: camera `wrist_camera` is ambiguous "
            "(write one of `left/wrist_camera`, `right/wrist_camera`)"
        ),
    ]


def test_first_grasp_needs_a_grasp_segment_and_segments_are_unchecked_without_a_plan():
    slip = "  - {type: slip, object: cube}\n  - {type: drop, object: cube, segment: 40}\n"
    assert _cross(slip, kinds=None) == []
    errors = _cross(slip, kinds=["other", "other"])
    assert (
        errors[0]
        == "faults.yaml:3:5: error: faults[0].after: the plan has no grasp segment to slip after"
    )
    assert errors[1].startswith("faults.yaml:4:41: error: faults[1].segment: no segment 40")


# --------------------------------------------------------------------------- schema


def test_the_schema_is_generated_with_the_others_and_agrees_with_the_loader():
    assert generated_schemas()[FAULTS_SCHEMA_FILENAME] == faults_schema_text()
    schema = json.loads(faults_schema_text())
    jsonschema.Draft7Validator.check_schema(schema)
    validator = jsonschema.Draft7Validator(schema)
    assert not list(validator.iter_errors(YAML(typ="safe").load(EVERY_TYPE)))
    assert list(
        validator.iter_errors(YAML(typ="safe").load(EXAMPLE.replace("offset_m", "offest_m")))
    )
    assert list(
        validator.iter_errors(YAML(typ="safe").load(EXAMPLE.replace("object_pose_error", "pose")))
    )
