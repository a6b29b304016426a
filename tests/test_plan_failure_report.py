"""A failed plan tells the user what to change: an unreachable goal placement is named as such."""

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
    result = CliRunner().invoke(app, ["plan", str(spec), "-o", str(tmp_path / "plan.json"), "--timeout", "1.5"])
    assert result.exit_code == 1
    assert "no path within the timeout" in result.output
    assert "tree 1 (from the goal configuration): 1 node in 1 state" in result.output
    assert "out of the grippers' reach" in result.output
    assert "Traceback" not in result.output
    assert not (tmp_path / "plan.json").exists()  # a failed plan writes nothing
