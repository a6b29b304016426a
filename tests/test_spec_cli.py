"""`taskc validate` and `taskc schema`: exit codes, human and JSON output."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from taskc.cli import app

ROOT = Path(__file__).resolve().parent.parent
CORPUS = ROOT / "tests" / "spec_corpus"
GOOD = str(ROOT / "specs" / "panda_pick_place.yaml")
runner = CliRunner()


def _run(*args: str):
    return runner.invoke(app, list(args))


def test_valid_spec_exits_0():
    result = _run("validate", GOOD)
    assert result.exit_code == 0, result.output
    assert "1 file valid" in result.output


def test_invalid_spec_exits_1_with_one_line_per_issue():
    result = _run("validate", str(CORPUS / "several_errors.yaml"))
    assert result.exit_code == 1
    lines = result.output.strip().splitlines()
    assert lines[0].endswith("several_errors.yaml:12:20: error: robots[0].grippers[0].clearance: "
                             "expected a number, got 'fast'")
    assert "several_errors.yaml:13:9: error: robots[0].grippers[0].lnk: unknown key `lnk`" in lines[1]
    assert lines[-1] == "2 errors in 1 file of 1 file checked"
    assert "Traceback" not in result.output


def test_warnings_alone_exit_0():
    result = _run("validate", str(CORPUS / "nonunit_quaternion.yaml"))
    assert result.exit_code == 0
    assert ": warning: objects[0].handles[0].pose.orientation: " in result.output
    assert result.output.strip().endswith("1 file valid (1 warning)")


def test_several_files_any_invalid_exits_1():
    result = _run("validate", GOOD, str(CORPUS / "unknown_link.yaml"))
    assert result.exit_code == 1
    assert result.output.strip().splitlines()[-1] == "1 error in 1 file of 2 files checked"


def test_missing_file_is_invalid_not_usage_error(tmp_path):
    missing = tmp_path / "nope.yaml"
    result = _run("validate", GOOD, str(missing))
    assert result.exit_code == 1
    assert f"{missing}: error: file not found" in result.output


def test_no_argument_is_usage_error():
    assert _run("validate").exit_code == 2
    assert _run("validate", "--no-such-option", GOOD).exit_code == 2


def test_binary_and_empty_files(tmp_path):
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(bytes(range(256)) * 4)
    latin1 = tmp_path / "latin1.yaml"
    latin1.write_bytes("name: caf\xe9\n".encode("latin-1"))
    directory = tmp_path / "folder.yaml"
    directory.mkdir()
    result = _run("validate", str(binary), str(latin1), str(directory), str(CORPUS / "empty_file.yaml"))
    assert result.exit_code == 1
    assert "binary.yaml:1:1: error: this is a binary file" in result.output
    assert "latin1.yaml:1:10: error: not UTF-8 text" in result.output
    assert "folder.yaml: error: is a directory" in result.output
    assert "empty_file.yaml:1:1: error: the file is empty" in result.output


def test_json_output():
    result = _run("validate", "--json", GOOD, str(CORPUS / "missing_required_key.yaml"),
                  str(CORPUS / "nonunit_quaternion.yaml"))
    assert result.exit_code == 1
    report = json.loads(result.output)
    assert report["ok"] is False
    good, bad, warned = report["files"]
    assert good == {"file": GOOD, "ok": True, "errors": [], "warnings": []}
    assert bad["ok"] is False and bad["warnings"] == []
    (error,) = bad["errors"]
    assert error["line"] == 9 and error["column"] == 9
    assert error["path"] == "robots[0].grippers[0].link"
    assert error["severity"] == "error"
    assert set(error) == {"file", "line", "column", "path", "message", "hint", "severity"}
    assert warned["ok"] is True and warned["warnings"][0]["severity"] == "warning"


def test_json_output_valid():
    result = _run("validate", "--json", GOOD)
    assert result.exit_code == 0
    assert json.loads(result.output)["ok"] is True


def test_schema_writes_and_checks(tmp_path):
    result = _run("schema", "-o", str(tmp_path))
    assert result.exit_code == 0, result.output
    written = tmp_path / "taskc-spec.schema.json"
    assert json.loads(written.read_text())["$schema"] == "http://json-schema.org/draft-07/schema#"
    assert _run("schema", "-o", str(tmp_path), "--check").exit_code == 0
    written.write_text("{}")
    assert _run("schema", "-o", str(tmp_path), "--check").exit_code == 1


def test_schema_check_covers_the_template_schema_and_the_committed_files(tmp_path):
    assert _run("schema", "-o", str(ROOT / "schemas"), "--check").exit_code == 0
    _run("schema", "-o", str(tmp_path))
    template = tmp_path / "taskc-template.schema.json"
    assert json.loads(template.read_text())["title"] == "taskc controller template"
    template.unlink()
    result = _run("schema", "-o", str(tmp_path), "--check")
    assert result.exit_code == 1 and "taskc-template.schema.json is stale or missing" in result.output
