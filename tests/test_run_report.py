"""The run report: round trip, byte-stable files, the schema, refusal of malformed reports."""

from __future__ import annotations

import json

import jsonschema
import pytest
from pydantic import ValidationError

from taskc.cli.spec_commands import generated_schemas
from taskc.errors import ArtifactError
from taskc.run.faults import load_faults_text
from taskc.run.report import (
    SCHEMA_FILENAME,
    Failure,
    FailureCause,
    ObjectReport,
    PoseError,
    RunReport,
    RunSettings,
    SegmentReport,
    Timing,
    dumps,
    read_report,
    report_schema_text,
    write_report,
)

KINDS = ["other", "grasp", "lift", "other", "put", "release", "other"]
FAULTS = load_faults_text(
    "version: 1\nfaults:\n"
    "  - {type: object_pose_error, object: cube, offset_m: [0.015, 0, 0], rotation_deg: [0, 0, 10]}\n"
    "  - {type: vision_dropout, probability: 0.5, from_s: 2.0, to_s: 3.0, seed: 4}\n",
    "faults.yaml",
).faults


def _settings(**changes) -> RunSettings:
    values = {
        "bundle": "out/bundle",
        "seed": 3,
        "vision": "oracle",
        "grasp": "friction",
        "no_vs": False,
        "control_rate_hz": 500.0,
        "physics_rate_hz": 1000.0,
        "camera_rates_hz": {"panda/wrist_camera": 10.0},
        "goal_position_tolerance_m": 0.005,
        "goal_angle_tolerance_rad": 0.05,
        "faults_file": "faults.yaml",
        "faults": FAULTS,
    }
    return RunSettings(**{**values, **changes})


def _segment(index: int, ok: bool = True) -> SegmentReport:
    kind = KINDS[index]
    vs = kind in ("grasp", "put")
    return SegmentReport(
        index=index,
        transition=f"panda/gripper > cube/top_y | f_{index}",
        kind=kind,
        ok=ok,
        state_reached=f"state {index + 1}",
        t_start_s=1.5 * index,
        duration_s=0.25,
        planned_duration_s=0.4,
        visual_servoing=vs,
        task_error=PoseError(position_m=0.0012, angle_rad=0.004) if kind != "other" else None,
    )


def _report(failed_at: int | None = None) -> RunReport:
    count = len(KINDS) if failed_at is None else failed_at + 1
    failure = (
        None
        if failed_at is None
        else Failure(
            segment=failed_at,
            cause=FailureCause.OBJECT_DROPPED,
            message="cube left panda/gripper at t 7.2 s",
        )
    )
    return RunReport(
        success=failed_at is None,
        failure=failure,
        settings=_settings(),
        segments=[_segment(i, ok=i != failed_at) for i in range(count)],
        objects=[ObjectReport(name="cube", position_error_m=0.0021, angle_error_rad=0.01)],
        timing=Timing(
            ticks=6000,
            simulated_s=12.0,
            wall_s=1.7,
            tick_p50_s=0.00031,
            tick_p95_s=0.00062,
            real_time_factor=7.06,
        ),
    )


def test_round_trip_gives_the_same_report(tmp_path):
    report = _report()
    json_path, md_path = write_report(tmp_path / "run", report)
    assert json_path == tmp_path / "run" / "report.json" and md_path.name == "report.md"
    back = read_report(json_path)
    assert back == report
    assert read_report(tmp_path / "run") == report  # the run directory works as well
    assert back.settings.faults[0].offset_m == [0.015, 0, 0]
    assert back.failure is None and back.segments[1].task_error.position_m == 0.0012


def test_a_failed_run_round_trips_with_its_cause(tmp_path):
    report = _report(failed_at=3)
    write_report(tmp_path, report)
    back = read_report(tmp_path / "report.json")
    assert back.failure.cause is FailureCause.OBJECT_DROPPED and back.failure.segment == 3
    document = json.loads((tmp_path / "report.json").read_text())
    assert document["failure"] == {
        "segment": 3,
        "cause": "object_dropped",
        "message": "cube left panda/gripper at t 7.2 s",
    }


def test_the_json_has_the_keys_the_runtime_issue_names(tmp_path):
    write_report(tmp_path, _report())
    document = json.loads((tmp_path / "report.json").read_text())
    assert (document["format"], document["version"]) == ("taskc-run-report", 1)
    assert {"success", "failure", "segments", "objects", "timing", "settings"} <= set(document)
    assert {"transition", "kind", "ok", "duration_s", "visual_servoing"} <= set(
        document["segments"][0]
    )
    assert set(document["objects"][0]) == {"name", "position_error_m", "angle_error_rad"}
    assert {"tick_p50_s", "tick_p95_s", "real_time_factor"} <= set(document["timing"])
    settings = document["settings"]
    assert (settings["seed"], settings["vision"], settings["grasp"], settings["no_vs"]) == (
        3,
        "oracle",
        "friction",
        False,
    )
    assert (
        settings["faults"][1]["type"] == "vision_dropout" and settings["control_rate_hz"] == 500.0
    )


def test_output_is_byte_stable(tmp_path):
    write_report(tmp_path / "a", _report(failed_at=2))
    write_report(tmp_path / "b", read_report(tmp_path / "a"))
    for name in ("report.json", "report.md"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    assert dumps(_report()) == dumps(_report())
    third = RunReport(
        **{
            **_report().__dict__,
            "timing": Timing(
                ticks=1,
                simulated_s=1.0,
                wall_s=3.0,
                tick_p50_s=0.1,
                tick_p95_s=0.2,
                real_time_factor=1.0 / 3.0,
            ),
        }
    )
    assert '"real_time_factor": 0.333333333333' in dumps(third)  # rounded to 12 decimals
    write_report(tmp_path / "c", third)
    write_report(tmp_path / "d", read_report(tmp_path / "c"))
    assert (tmp_path / "c" / "report.json").read_bytes() == (
        tmp_path / "d" / "report.json"
    ).read_bytes()


def test_markdown_says_what_a_person_needs(tmp_path):
    write_report(tmp_path, _report(failed_at=4))
    text = (tmp_path / "report.md").read_text()
    assert text.startswith("# Run report: FAILED")
    assert "**Failure** in segment 4: `object_dropped`: cube left panda/gripper at t 7.2 s" in text
    assert (
        "| vision | oracle (true tag poses" in text
        and "| grasp | friction (the fingers hold" in text
    )
    assert "| visual servoing | on |" in text
    assert (
        "`object_pose_error` (object cube, offset_m [0.015, 0.0, 0.0], rotation_deg [0.0, 0.0, 10.0]); "
        "`vision_dropout` (probability 0.5, from_s 2.0, to_s 3.0, seed 4) |"
    ) in text
    assert (
        "| 1 | `panda/gripper > cube/top_y \\| f_1` | grasp | yes | `state 2` | 0.250 s | 0.400 s | yes | "
        "1.20 mm, 0.23° |"
    ) in text
    assert "| 4 | `panda/gripper > cube/top_y \\| f_4` | put | **no** |" in text
    assert "| `cube` | 2.10 mm | 0.57° | yes |" in text
    assert (
        "| tick p50 / p95 | 0.310 ms / 0.620 ms |" in text
        and "| real-time factor | 7.06× |" in text
    )
    write_report(
        tmp_path,
        RunReport(
            **{
                **_report().__dict__,
                "settings": _settings(no_vs=True, vision="render", grasp="fixed", faults=[]),
            }
        ),
    )
    text = (tmp_path / "report.md").read_text()
    assert "| visual servoing | off (`--no-vs`: kinematic forms) |" in text
    assert "| faults (`faults.yaml`) | none |" in text
    assert (
        "| vision | render (PyBullet camera images" in text
        and "| grasp | fixed (a fixed constraint" in text
    )


def test_an_object_beyond_the_goal_tolerance_or_without_a_final_pose_is_flagged(tmp_path):
    objects = [
        ObjectReport(name="cube", position_error_m=0.012, angle_error_rad=0.01),
        ObjectReport(name="box", position_error_m=None, angle_error_rad=None),
    ]
    report = RunReport(**{**_report(failed_at=1).__dict__, "objects": objects})
    write_report(tmp_path, report)
    text = (tmp_path / "report.md").read_text()
    assert "| `cube` | 12.00 mm | 0.57° | **no** |" in text and "| `box` | — | — | **no** |" in text
    assert read_report(tmp_path).objects[1].position_error_m is None


def test_the_schema_is_generated_with_the_others_and_accepts_a_written_report(tmp_path):
    assert generated_schemas()[SCHEMA_FILENAME] == report_schema_text()
    schema = json.loads(report_schema_text())
    jsonschema.Draft7Validator.check_schema(schema)
    write_report(tmp_path, _report(failed_at=0))
    document = json.loads((tmp_path / "report.json").read_text())
    assert not list(jsonschema.Draft7Validator(schema).iter_errors(document))
    document["failure"]["cause"] = "tired"
    assert list(jsonschema.Draft7Validator(schema).iter_errors(document))


# --------------------------------------------------------------------------- refusals


def _written(tmp_path, edit) -> str:
    write_report(tmp_path, _report(failed_at=2))
    path = tmp_path / "report.json"
    document = json.loads(path.read_text())
    edit(document)
    path.write_text(json.dumps(document))
    return str(path)


@pytest.mark.parametrize(
    "edit, expected",
    [
        (lambda d: d.update(format="taskc-plan"), "not a taskc run report (format 'taskc-plan'"),
        (lambda d: d.update(version=2), "run report version 2 is not supported by this taskc"),
        (lambda d: d.pop("timing"), "malformed run report: `timing`: Field required"),
        (lambda d: d["segments"][1].update(duration_s="long"), "`segments[1].duration_s`"),
        (lambda d: d["segments"][0].update(kind="hover"), "`segments[0].kind`"),
        (
            lambda d: d["segments"][0].pop("visual_servoing"),
            "`segments[0].visual_servoing`: Field required",
        ),
        (
            lambda d: d["failure"].update(cause="tired"),
            "`failure.cause`: unknown failure cause 'tired' (causes: object_dropped,",
        ),
        (lambda d: d["objects"][0].update(position_error_m=-1.0), "`objects[0].position_error_m`"),
        (lambda d: d["settings"].update(vision="dream"), "`settings.vision`"),
        (
            lambda d: d["settings"]["faults"][0].update(offest_m=[0, 0, 0]),
            "`settings.faults[0].object_pose_error",
        ),
        (lambda d: d["timing"].update(extra=1), "`timing.extra`: Extra inputs are not permitted"),
        (lambda d: d.update(success=True), "`success` must be true exactly when `failure` is null"),
        (
            lambda d: d["segments"].pop(1),
            "segments must be indexed 0, 1, 2, ... in order, got [0, 2]",
        ),
        (lambda d: d.update(segments=5), "`segments`"),
    ],
)
def test_malformed_reports_are_refused_naming_file_and_field(tmp_path, edit, expected):
    path = _written(tmp_path, edit)
    with pytest.raises(ArtifactError) as caught:
        read_report(path)
    assert str(caught.value).startswith(path) and expected in str(caught.value), str(caught.value)


@pytest.mark.parametrize(
    "text, expected",
    [
        (
            '{"format": "taskc-run-report", "version": 1, "success": tr',
            "not JSON, truncated or corrupted",
        ),
        (
            '{"format": "taskc-run-report", "version": 1, "timing": {"wall_s": NaN}}',
            ":1:67: non-finite number `NaN`",
        ),
        ("[1, 2]", "not a taskc run report (format 'list'"),
    ],
)
def test_truncated_or_foreign_files_are_refused(tmp_path, text, expected):
    path = tmp_path / "report.json"
    path.write_text(text)
    with pytest.raises(ArtifactError, match="report.json") as caught:
        read_report(path)
    assert expected in str(caught.value)


def test_a_missing_report_or_run_directory(tmp_path):
    with pytest.raises(ArtifactError, match="no such run report"):
        read_report(tmp_path / "report.json")
    with pytest.raises(ArtifactError, match="is not a run directory: report.json is missing"):
        read_report(tmp_path)


def test_a_nan_cannot_even_be_put_into_a_report():
    with pytest.raises(ValidationError, match="finite"):
        ObjectReport(name="cube", position_error_m=float("nan"), angle_error_rad=0.0)


def test_a_successful_run_cannot_hold_a_failed_segment():
    with pytest.raises(ValidationError, match="a successful run has every segment `ok`"):
        RunReport(**{**_report().__dict__, "segments": [_segment(0, ok=False)]})
