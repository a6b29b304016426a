"""A failed plan tells the user what to change: an unreachable goal placement is named as such,
before any search (taskc.graph.reachability), with the spec line."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from taskc.cli import app

ROOT = Path(__file__).resolve().parent.parent
GOAL = "cube: {pose: {position: [0.45, 0.15, 0.025]}}"
OUT_OF_REACH = "cube: {pose: {position: [0.76, 0.56, 0.025]}}"  # on the table (its margin kept), 0.94 m from the base


def test_goal_out_of_reach_is_reported_with_a_hint(tmp_path):
    text = (ROOT / "specs" / "panda_pick_place.yaml").read_text()
    assert GOAL in text
    spec = tmp_path / "far.yaml"
    spec.write_text(text.replace(GOAL, OUT_OF_REACH))
    result = CliRunner().invoke(app, ["plan", str(spec), "-o", str(tmp_path / "plan.json"), "--timeout", "30"])
    assert result.exit_code == 1
    line = next(i for i, row in enumerate(spec.read_text().splitlines(), 1) if OUT_OF_REACH in row)
    output = " ".join(result.output.split())  # rich wraps long lines
    assert f"far.yaml:{line}:" in output
    assert "object `cube` cannot be grasped at its goal placement (position [0.76, 0.56, 0.025]" in output
    assert "iterations" not in output  # refused before the search, not after its timeout
    assert "Traceback" not in result.output
    assert not (tmp_path / "plan.json").exists()  # a failed plan writes nothing
