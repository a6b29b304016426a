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


def test_physics_rate_must_be_a_multiple_of_the_control_rate(tmp_path, pick_place_spec):
    from taskc.control import compile_bundle, write_bundle
    from taskc.graph import build_graph
    from taskc.plan.planner import plan_world
    from taskc.world import build_world

    world = build_world(pick_place_spec)
    graph = build_graph(world)
    outcome = plan_world(world, graph, pick_place_spec, tmp_path / "plan.json", seed=0)
    bundle = write_bundle(compile_bundle(outcome.plan, graph, world=world), tmp_path / "bundle")
    result = CliRunner().invoke(app, ["run", str(bundle), "--sim", "--physics-hz", "750", "-o", str(tmp_path / "r")])
    assert result.exit_code == 1 and "not a whole multiple" in result.output and "--physics-hz 1000" in result.output
