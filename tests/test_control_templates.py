"""Controller templates: the built-in ones load, bad ones give line:col issues, the schema is in sync."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from taskc.control.templates import (
    KINDS,
    TEMPLATE_SCHEMA_FILENAME,
    builtin_template_dir,
    load_template,
    load_template_text,
    load_templates,
    template_schema_text,
)
from taskc.errors import SpecError

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("kind", KINDS)
def test_builtin_template_loads(kind):
    path = builtin_template_dir() / f"{kind}.yaml"
    template = load_template(path)
    assert template.kind == kind
    levels = [t.level for t in template.tasks]
    assert levels == sorted(levels) and levels[0] == 1 and levels[-1] == 3
    assert path.read_text().startswith("# yaml-language-server: $schema=../schemas/taskc-template.schema.json")


def test_builtin_stacks_follow_the_paper():
    templates = load_templates()
    assert {t.relation for t in templates["grasp"].tasks if t.relation} == {"object_in_gripper"}
    assert {t.relation for t in templates["put"].tasks if t.relation} == {"object_in_surface"}
    loop = [t for t in templates["loop"].tasks if t.type == "relative_pose"]
    assert loop[0].relation == "gripper_in_gripper" and loop[0].fallback.reference == "frozen_at_start"
    assert not [t for t in templates["other"].tasks if t.level == 2]
    assert templates["grasp"].gripper.at_end == "close" and templates["release"].gripper.at_start == "open"


BAD = """\
version: 1
kind: put
tasks:
  - {type: fixed_base, level: 2, priority: hard}
  - type: relative_pose
    relation: object_in_gripper
    level: 2
    priority: scaled
    gain: -1
  - {type: posture, level: 3, priority: soft, wieght: 2}
"""


def test_bad_template_reports_line_and_column():
    with pytest.raises(SpecError) as caught:
        load_template_text(BAD, "bad.yaml")
    found = {(i.line, i.column, i.path) for i in caught.value.issues}
    assert (4, 5, "tasks[0]") in found  # system task at level 2
    assert (9, 11, "tasks[1].gain") in found
    assert (10, 47, "tasks[2].wieght") in found
    assert "did you mean `weight`" in str(caught.value)


def test_relation_must_fit_the_kind():
    text = BAD.replace("level: 2, priority: hard", "level: 1, priority: hard").replace("gain: -1", "gain: 1")
    text = text.replace("wieght", "weight")
    with pytest.raises(SpecError) as caught:
        load_template_text(text, "put.yaml")
    (issue,) = caught.value.issues
    assert (issue.line, issue.column, issue.path) == (6, 15, "tasks[1].relation")
    assert "object_in_surface" in issue.hint


def test_yaml_syntax_error_is_positioned(tmp_path):
    (tmp_path / "grasp.yaml").write_text("kind: grasp\ntasks: [\n")
    with pytest.raises(SpecError) as caught:
        load_templates(tmp_path)
    assert caught.value.issues[0].line is not None
    assert str(tmp_path / "grasp.yaml") in str(caught.value)


def test_user_directory_overrides_some_kinds(tmp_path):
    text = (builtin_template_dir() / "grasp.yaml").read_text().replace("gain: 20.0", "gain: 7.5")
    (tmp_path / "grasp.yaml").write_text(text)
    templates = load_templates(tmp_path)
    assert templates.sources["grasp"] == tmp_path / "grasp.yaml"
    assert templates.sources["put"].parent == builtin_template_dir()
    assert [t.gain for t in templates["grasp"].tasks if t.type == "relative_pose"] == [7.5]


def test_file_name_must_match_kind(tmp_path):
    (tmp_path / "lift.yaml").write_text((builtin_template_dir() / "grasp.yaml").read_text())
    with pytest.raises(SpecError, match="kind `grasp`"):
        load_templates(tmp_path)


def test_template_schema_in_sync():
    on_disk = (ROOT / "schemas" / TEMPLATE_SCHEMA_FILENAME).read_text()
    assert on_disk == template_schema_text(), "regenerate with taskc.control.templates.template_schema_text()"
    assert json.loads(on_disk)["properties"]["kind"]["enum"] == list(KINDS)
