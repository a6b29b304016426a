"""The search's budget: an iteration budget gives the same bytes; what ended a run is reported."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from taskc.cli import app
from taskc.plan.artifact import read_plan, write_plan
from taskc.plan.planner import plan_spec, summary

SPECS = Path(__file__).resolve().parents[1] / "specs"


def test_iteration_budget_gives_identical_bytes_and_records_the_budget(tmp_path):
    paths = []
    for name in ("a", "b"):
        out = tmp_path / f"{name}.json"
        outcome = plan_spec(SPECS / "panda_pick_place.yaml", out, seed=5, max_iterations=300)
        assert outcome.success
        write_plan(out, outcome.plan, outcome.timing)
        paths.append(out)
    assert paths[0].read_bytes() == paths[1].read_bytes()
    stats = read_plan(paths[0]).stats
    assert (stats.max_iterations, stats.timeout_s, stats.stopped_by) == (300, None, "goal")


def test_a_run_out_of_iterations_says_so(tmp_path):
    outcome = plan_spec(SPECS / "dual_panda_box_flip.yaml", tmp_path / "p.json", seed=0, max_iterations=1)
    assert not outcome.success
    out = summary(outcome)
    assert out["stopped_by"] == "iterations" and out["stats"]["stopped_by"] == "iterations"
    assert "after 1 iterations" in out["message"]


def test_a_run_stopped_by_the_timeout_says_so(tmp_path):
    result = CliRunner().invoke(app, ["plan", str(SPECS / "dual_panda_box_flip.yaml"), "-o",
                                      str(tmp_path / "p.json"), "--timeout", "0.01", "--json"])
    assert result.exit_code == 1
    assert '"stopped_by": "timeout"' in result.output
    assert "stopped by the timeout of 0.01 s" in result.output
