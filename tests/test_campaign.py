"""`taskc campaign`: fault ranges and draws, resumable results, the summary, Ray against local."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from taskc.cli import app
from taskc.errors import SpecError
from taskc.run.campaign import CampaignError, campaign_settings, open_campaign, read_results, run_campaign
from taskc.run.fault_ranges import (
    DEFAULT_RANGES,
    RANGES_SCHEMA_FILENAME,
    DrawTargets,
    draw_faults,
    load_ranges,
    load_ranges_text,
    ranges_schema_text,
)

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "specs" / "panda_pick_place.yaml"
TARGETS = DrawTargets(("cube",), ("panda/panda_joint1", "panda/panda_joint2"), "cube")


def test_the_shipped_ranges_file_is_the_default():
    assert load_ranges(ROOT / "specs" / "faults" / "campaign_ranges.yaml") == DEFAULT_RANGES


def test_the_committed_schema_is_current_and_takes_the_shipped_file():
    import jsonschema
    from ruamel.yaml import YAML

    committed = ROOT / "schemas" / RANGES_SCHEMA_FILENAME
    assert committed.read_text() == ranges_schema_text(), "stale: run `taskc schema`"
    shipped = YAML(typ="safe").load((ROOT / "specs" / "faults" / "campaign_ranges.yaml").read_text())
    jsonschema.validate(shipped, json.loads(committed.read_text()))
    shipped["ranges"]["slip"]["offset_m"] = [0.01]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(shipped, json.loads(committed.read_text()))


def test_draws_depend_on_campaign_seed_and_trial_only_and_stay_in_their_ranges():
    first = draw_faults(DEFAULT_RANGES, TARGETS, seed=7, trial=3)
    assert draw_faults(DEFAULT_RANGES, TARGETS, seed=7, trial=3) == first
    assert draw_faults(DEFAULT_RANGES, TARGETS, seed=7, trial=4).faults != first.faults
    assert draw_faults(DEFAULT_RANGES, TARGETS, seed=8, trial=3).faults != first.faults
    for trial in range(50):
        by_type = {}
        for fault in draw_faults(DEFAULT_RANGES, TARGETS, seed=0, trial=trial).faults:
            by_type.setdefault(fault["type"], []).append(fault)
        pose, slip = by_type["object_pose_error"][0], by_type["slip"][0]
        assert pose["offset_m"][2] == 0.0 and pose["rotation_deg"][:2] == [0.0, 0.0]
        assert np.linalg.norm(pose["offset_m"]) <= 0.02 and abs(pose["rotation_deg"][2]) <= 15.0
        # a box between flat pads slides along gripper x and turns about gripper y only
        assert slip["offset_m"][1:] == [0.0, 0.0] and abs(slip["offset_m"][0]) <= 0.015
        assert slip["rotation_deg"][0] == slip["rotation_deg"][2] == 0.0
        assert abs(slip["rotation_deg"][1]) <= 10.0
        assert [f["joint"] for f in by_type["joint_offset"]] == list(TARGETS.joints)
        assert all(abs(f["offset_rad"]) <= 0.02 for f in by_type["joint_offset"])
        assert 0 <= by_type["vision_dropout"][0]["probability"] <= 0.3
        assert 0 <= by_type["vision_latency"][0]["latency_s"] <= 0.1


def test_ranges_file_errors_carry_file_line_column():
    text = ("version: 1\n"
            "ranges:\n"
            "  slip: {offset_m: [0.02, 0.01]}\n"
            "  vision_dropout: {probability: [0, 1.5]}\n"
            "  joint_ofset: {offset_rad: [0, 0.02]}\n")
    with pytest.raises(SpecError) as caught:
        load_ranges_text(text, "ranges.yaml")
    lines = [issue.format() for issue in caught.value.issues]
    assert any(line.startswith("ranges.yaml:3:20: error: ranges.slip.offset_m:") and "above its high end" in line
               for line in lines), lines
    assert any(line.startswith("ranges.yaml:4:33:") and "at most 1" in line for line in lines), lines
    assert any(line.startswith("ranges.yaml:5:3:") and "joint_offset" in line for line in lines), lines


def test_a_directory_of_another_campaign_is_refused(tmp_path):
    open_campaign(tmp_path / "c", campaign_settings(SPEC, None, seed=0, vision="oracle"))
    with pytest.raises(CampaignError, match="another campaign.*seed"):
        open_campaign(tmp_path / "c", campaign_settings(SPEC, None, seed=1, vision="oracle"))
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(CampaignError, match="not empty"):
        open_campaign(tmp_path / "other", campaign_settings(SPEC, None, seed=0, vision="oracle"))


def test_a_campaign_made_by_other_code_is_not_resumed(tmp_path):
    """campaign.json records taskc's version and the sha256 of its sources; a resume by other code
    (or into a directory from before the record) is refused, naming both versions."""
    import json

    from taskc.run.campaign import code_fingerprint

    settings = campaign_settings(SPEC, None, seed=0, vision="oracle")
    open_campaign(tmp_path / "c", settings)
    path = tmp_path / "c" / "campaign.json"
    stored = json.loads(path.read_text())
    running = code_fingerprint()
    assert stored["taskc"] == running and len(running["code_sha256"]) == 64
    open_campaign(tmp_path / "c", settings)  # same code: resumes
    stored["taskc"]["code_sha256"] = "0" * 64
    path.write_text(json.dumps(stored))
    with pytest.raises(CampaignError, match=r"made by taskc .* \(code 000000000000\).*mix trials of two versions"):
        open_campaign(tmp_path / "c", settings)
    del stored["taskc"]
    path.write_text(json.dumps(stored))
    with pytest.raises(CampaignError, match="did not record its code"):
        open_campaign(tmp_path / "c", settings)


def test_a_line_cut_short_by_a_crash_is_dropped(tmp_path):
    (tmp_path / "results.jsonl").write_text('{"trial": 0}\n{"trial": 1, "vs": {"succ')
    assert list(read_results(tmp_path)) == [0]
    assert (tmp_path / "results.jsonl").read_text() == '{"trial": 0}\n'


def _campaign(directory: Path, trials: int, *extra: str):
    return CliRunner().invoke(app, ["campaign", str(SPEC), "--trials", str(trials), "--vision", "oracle",
                                    "-o", str(directory), *extra])


@pytest.fixture(scope="module")
def local_campaign(tmp_path_factory) -> Path:
    """Trial 0 alone (one worker), then trials 0-2 (two workers): the second run resumes."""
    directory = tmp_path_factory.mktemp("campaign") / "local"
    first = _campaign(directory, 1, "--workers", "1")
    assert first.exit_code == 0, first.output
    assert "1 trials run, 0 already done" in first.output
    line_0 = (directory / "results.jsonl").read_text()
    second = _campaign(directory, 3, "--workers", "2")
    assert second.exit_code == 0, second.output
    assert "2 trials run, 1 already done" in second.output
    text = (directory / "results.jsonl").read_text()
    assert text.startswith(line_0) and len(text.splitlines()) == 3
    return directory


def test_resume_runs_only_the_missing_trials_and_the_summary_has_its_keys(local_campaign):
    assert sorted(read_results(local_campaign)) == [0, 1, 2]
    summary = json.loads((local_campaign / "summary.json").read_text())
    assert summary["trials"] == 3
    for mode in ("vs", "no_vs"):
        figures = summary[mode]
        for key in ("success_rate", "position_error_median_m", "angle_error_median_rad", "position_error_p95_m"):
            assert isinstance(figures[key], float), (mode, key)
        low, high = figures["success_rate_ci95"]
        assert low <= figures["success_rate"] <= high
        assert sum(figures["failures"].values()) == 3 - figures["successes"]
    assert (local_campaign / "errors.png").stat().st_size > 0
    assert (local_campaign / "success_vs_fault_size.png").stat().st_size > 0
    again = _campaign(local_campaign, 3)
    assert "0 trials run, 3 already done" in again.output


def _without_timing(directory: Path, trials: int) -> list[dict]:
    records = read_results(directory)
    return [{k: v for k, v in records[i].items() if k != "timing"} for i in range(trials)]


@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="ray is not installed (pip install "
                    "'taskc[campaign]'): the Ray executor is not tested")
def test_ray_executor_gives_the_local_executors_results(local_campaign, tmp_path, monkeypatch):
    monkeypatch.setenv("RAY_AUTH_MODE", "disabled")  # read when ray is imported
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"RAY_AUTH_MODE": "disabled"}})
    try:
        settings = campaign_settings(SPEC, None, seed=0, vision="oracle")
        result = run_campaign(tmp_path / "ray", settings, 2, executor="ray")
    finally:
        ray.shutdown()
    assert result.ran == 2
    assert _without_timing(tmp_path / "ray", 2) == _without_timing(local_campaign, 2)


def test_recover_adds_a_third_column_on_the_same_draws(tmp_path):
    """`--recover` runs each draw a third time, closed loop with recovery, beside VS and no-VS."""
    from typer.testing import CliRunner

    from taskc.cli import app

    ranges = tmp_path / "drops.yaml"
    ranges.write_text("version: 1\nranges: {}\n")
    result = CliRunner().invoke(app, ["campaign", str(SPEC), "--trials", "1", "--vision", "oracle", "--workers", "1",
                                      "--faults", str(ranges), "--recover", "-o", str(tmp_path / "c")])
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "c" / "summary.json").read_text())
    assert {"vs", "no_vs", "vs_recover"} <= set(summary)
    assert summary["vs_recover"]["success_rate"] == summary["vs"]["success_rate"] == 1.0  # nothing to recover
    assert "closed loop + recovery" in (tmp_path / "c" / "summary.md").read_text()
