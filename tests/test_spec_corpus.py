"""The corpus of wrong specs: each reports exactly its expected issues, at the right place."""

from __future__ import annotations

from pathlib import Path

import pytest
from ruamel.yaml import YAML

from taskc.errors import SpecError, SpecIssue
from taskc.spec.loader import load_spec

CORPUS = Path(__file__).resolve().parent / "spec_corpus"
EXPECTED: dict[str, list[dict]] = YAML(typ="safe").load((CORPUS / "expected.yaml").read_text())


def _issues(name: str) -> list[SpecIssue]:
    try:
        document = load_spec(CORPUS / f"{name}.yaml")
    except SpecError as error:
        return error.issues
    return document.warnings


def test_every_corpus_file_has_expectations():
    files = {p.stem for p in CORPUS.glob("*.yaml")} - {"expected"}
    assert files == set(EXPECTED)
    assert len([name for name, issues in EXPECTED.items() if issues]) >= 25


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_corpus_case(name):
    issues = _issues(name)
    expected = EXPECTED[name]
    shown = "\n".join(i.format() for i in issues)
    assert len(issues) == len(expected), f"expected {len(expected)} issues, got:\n{shown}"
    for want in expected:
        matching = [
            i for i in issues
            if i.line == want["line"] and i.column == want["column"] and i.path == want["path"]
            and i.severity == want.get("severity", "error")
        ]
        assert matching, f"no issue at {want['line']}:{want['column']} {want['path']!r}; got:\n{shown}"
        issue = matching[0]
        assert want["message"] in issue.message, shown
        if "hint" in want:
            assert issue.hint is not None and want["hint"] in issue.hint, shown
        assert issue.file.endswith(f"{name}.yaml")


def test_issue_format_names_file_line_column_path():
    (issue,) = _issues("unknown_key_typo")
    assert issue.format().endswith(
        "unknown_key_typo.yaml:12:9: error: robots[0].grippers[0].clearence: "
        "unknown key `clearence` (did you mean `clearance`?)")


def test_nonunit_quaternion_is_normalized():
    document = load_spec(CORPUS / "nonunit_quaternion.yaml")
    assert document.spec.objects[0].handles[0].pose.orientation == [1.0, 0.0, 0.0, 0.0]
