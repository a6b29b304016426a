"""`taskc run` from the command line: the spec shortcut (plan, compile, run), JSON output, usage errors."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from taskc.cli import app


def test_run_spec_shortcut_plans_compiles_and_runs(tmp_path, pick_place_spec):
    result = CliRunner().invoke(app, ["run", str(pick_place_spec), "--sim", "--vision", "oracle", "--json",
                                      "-o", str(tmp_path / "run")])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["success"] is True and report["failure"] is None
    assert {"transition", "kind", "ok", "duration_s", "visual_servoing"} <= set(report["segments"][0])
    assert {"name", "position_error_m", "angle_error_rad"} <= set(report["objects"][0])
    assert {"tick_p50_s", "tick_p95_s", "real_time_factor"} <= set(report["timing"])
    assert (tmp_path / "run" / "plan.json").is_file() and (tmp_path / "run" / "bundle" / "manifest.json").is_file()
    assert (tmp_path / "run" / "report.json").is_file()


def test_run_usage_errors_are_one_message(tmp_path, pick_place_spec):
    no_sim = CliRunner().invoke(app, ["run", str(pick_place_spec), "-o", str(tmp_path / "r")])
    assert no_sim.exit_code == 1 and "--sim" in no_sim.output
    bad_vision = CliRunner().invoke(app, ["run", str(pick_place_spec), "--sim", "--vision", "camera"])
    assert bad_vision.exit_code == 2 and "render" in bad_vision.output
    missing = CliRunner().invoke(app, ["run", str(tmp_path / "nothing"), "--sim", "--json"])
    assert missing.exit_code == 1
    assert "not found" in json.loads(missing.output)["message"]
    assert not (tmp_path / "r").exists()
