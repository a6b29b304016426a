"""`taskc init`: every robot choice writes a spec that validates, plans and passes the checker."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from taskc.cli import app
from taskc.spec.resolve import pybullet_data_dir
from taskc.spec.schema import spec_schema_path
from taskc.spec.starter import longest_chain

runner = CliRunner()


def _run(*args: str):
    return runner.invoke(app, [str(a) for a in args])


def _plans_and_checks(spec: Path) -> None:
    validated = _run("validate", spec)
    assert validated.exit_code == 0, validated.output
    assert "1 file valid" in validated.output
    plan = spec.with_suffix(".plan.json")
    planned = _run("plan", spec, "-o", plan, "--seed", "0", "--timeout", "30")
    assert planned.exit_code == 0, planned.output
    checked = _run("check", plan)
    assert checked.exit_code == 0, checked.output


@pytest.mark.parametrize("robot", ["panda", "kuka", "ur5"])
def test_built_in_robot_spec_validates_and_plans_as_written(tmp_path, robot):
    spec = tmp_path / "elsewhere" / f"my_{robot}.yaml"
    written = _run("init", spec, "--robot", robot)
    assert written.exit_code == 0, written.output
    first = spec.read_text().splitlines()[0]
    assert first == f"# yaml-language-server: $schema={spec_schema_path()}"
    assert spec_schema_path().is_absolute() and spec_schema_path().is_file()
    assert f"name: my_{robot}" in spec.read_text()
    _plans_and_checks(spec)


def test_urdf_path_spec_validates_and_plans_with_the_urdf_beside_it(tmp_path):
    shutil.copytree(pybullet_data_dir() / "kuka_iiwa", tmp_path / "kuka_iiwa")
    spec = tmp_path / "arm.yaml"
    written = _run("init", spec, "--robot", tmp_path / "kuka_iiwa" / "model.urdf")
    assert written.exit_code == 0, written.output
    text = spec.read_text()
    assert "urdf: kuka_iiwa/model.urdf" in text  # relative: moves with the spec
    assert "link: lbr_iiwa_link_7" in text  # the end of the longest chain
    assert "check and edit" in text
    _plans_and_checks(spec)


def test_init_refuses_to_overwrite_without_force(tmp_path):
    spec = tmp_path / "mine.yaml"
    spec.write_text("# my own work\n")
    refused = _run("init", spec)
    assert refused.exit_code == 1
    assert "exists" in refused.output and "--force" in refused.output
    assert spec.read_text() == "# my own work\n"
    forced = _run("init", spec, "--force")
    assert forced.exit_code == 0, forced.output
    assert spec.read_text().startswith("# yaml-language-server: $schema=")


def test_unknown_robot_is_refused_with_the_choices(tmp_path):
    result = _run("init", tmp_path / "x.yaml", "--robot", "r2d2")
    assert result.exit_code == 1
    assert "panda, kuka, ur5" in result.output and "URDF" in result.output
    assert not (tmp_path / "x.yaml").exists()


def test_longest_chain_follows_the_deepest_branch_first_in_file_order(tmp_path):
    urdf = tmp_path / "tree.urdf"
    links = "".join(f'<link name="{n}"/>' for n in ("base", "a", "b1", "b2", "c", "tip1", "tip2"))
    joints = [("base", "a"), ("a", "b1"), ("a", "b2"), ("b2", "c"), ("c", "tip1"), ("c", "tip2")]
    urdf.write_text(f'<robot name="tree">{links}' + "".join(
        f'<joint name="{p}_{c}" type="fixed"><parent link="{p}"/><child link="{c}"/></joint>'
        for p, c in joints) + "</robot>")
    assert longest_chain(urdf) == ["base", "a", "b2", "c", "tip1"]
