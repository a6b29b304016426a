"""Bad input on every command: one `error:` message naming the path, exit code 1, never a traceback."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from taskc.cli import app

ROOT = Path(__file__).resolve().parent.parent
SPEC = str(ROOT / "specs" / "panda_pick_place.yaml")
runner = CliRunner()


def _fails_cleanly(args: list[str], *expected: str):
    result = runner.invoke(app, args)
    assert result.exit_code == 1, (args, result.exit_code, result.output)
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert "Traceback" not in result.output
    for text in expected:
        assert text in result.output, (args, result.output)
    return result


@pytest.mark.parametrize("args", [
    ["validate", "{missing}"], ["inspect", "{missing}"], ["view", "{missing}", "--html", "{tmp}/s.html"],
    ["graph", "{missing}", "-o", "{tmp}/g"], ["plan", "{missing}", "-o", "{tmp}/p.json"],
    ["compile", "{missing}", "-o", "{tmp}/b"], ["check", "{missing}"],
], ids=lambda a: a[0])
def test_a_path_that_does_not_exist(args, tmp_path):
    missing = str(tmp_path / "no_such_file.yaml")
    _fails_cleanly([a.format(missing=missing, tmp=tmp_path) for a in args], "no_such_file.yaml")


@pytest.fixture()
def a_file(tmp_path) -> Path:
    path = tmp_path / "a_file"
    path.write_text("not a directory\n")
    return path


@pytest.mark.parametrize("command", ["graph", "view", "schema"])
def test_an_output_path_under_a_regular_file(command, a_file):
    args = {"graph": ["graph", SPEC, "-o", f"{a_file}/out"],
            "view": ["view", SPEC, "--html", f"{a_file}/out/scene.html"],
            "schema": ["schema", "-o", f"{a_file}/out"]}[command]
    _fails_cleanly(args, "error:", str(a_file))


def test_graph_json_reports_an_os_error_as_json(a_file):
    result = _fails_cleanly(["graph", SPEC, "-o", f"{a_file}/out", "--json"])
    report = json.loads(result.output)
    assert report["ok"] is False and report["error"] == "OSError" and str(a_file) in report["message"]


def test_bundle_cannot_be_written_under_a_file(a_file, pick_place_world):
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from control_synth import synthetic_plan

    from taskc.control import compile_bundle, write_bundle
    from taskc.errors import ArtifactError

    bundle = compile_bundle(synthetic_plan(pick_place_world), world=pick_place_world)
    with pytest.raises(ArtifactError, match="cannot write the bundle"):
        write_bundle(bundle, a_file / "bundle")


def test_truncated_plan_and_plan_as_directory(tmp_path):
    truncated = tmp_path / "plan.json"
    truncated.write_text('{"format": "taskc-plan", "version": 1, "segments": [{"times": [0.0, ')
    _fails_cleanly(["compile", str(truncated), "-o", str(tmp_path / "b")], "plan.json", "truncated")
    _fails_cleanly(["check", str(truncated)], "plan.json", "truncated")
    _fails_cleanly(["compile", str(tmp_path), "-o", str(tmp_path / "b")], "is a directory, not a plan file")


def test_inspect_says_what_a_json_artifact_is(tmp_path):
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps({"format": "taskc-plan", "version": 1, "segments": []}))
    _fails_cleanly(["inspect", str(plan)], "is a plan", "taskc check")


def test_markup_in_a_message_is_printed_verbatim(tmp_path):
    path = tmp_path / "[bold]odd[/bold].yaml"
    _fails_cleanly(["inspect", str(path)], "[bold]odd[/bold].yaml")
