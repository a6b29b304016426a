"""File references: relative to the spec, `package://` through package_dirs then ROS_PACKAGE_PATH, short forms."""

from __future__ import annotations

import pytest

from taskc.errors import ResolveError
from taskc.spec.resolve import resolve_path


@pytest.fixture()
def packages(tmp_path):
    """Two package roots, each with a `toy_description` package; the spec lives in tmp_path/specs."""
    for root in ("first", "second"):
        urdf = tmp_path / root / "toy_description" / "urdf" / "toy.urdf"
        urdf.parent.mkdir(parents=True)
        urdf.write_text(f"<robot name='{root}'/>")
    (tmp_path / "specs").mkdir()
    return tmp_path


def test_package_dirs_are_relative_to_the_spec_and_come_first(packages, monkeypatch):
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(packages / "second"))
    found = resolve_path("package://toy_description/urdf/toy.urdf", packages / "specs", ["../first"], "URDF")
    assert found == (packages / "first" / "toy_description" / "urdf" / "toy.urdf").resolve()


def test_ros_package_path_is_searched(packages, monkeypatch):
    monkeypatch.setenv("ROS_PACKAGE_PATH", f"{packages / 'nowhere'}:{packages / 'second'}")
    found = resolve_path("package://toy_description/urdf/toy.urdf", packages / "specs", [], "URDF")
    assert found.read_text() == "<robot name='second'/>"


def test_a_missing_package_file_lists_every_directory_searched(packages, monkeypatch):
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(packages / "second"))
    with pytest.raises(ResolveError) as error:
        resolve_path("package://toy_description/urdf/other.urdf", packages / "specs", ["../first"], "URDF")
    message = str(error.value)
    assert "package://toy_description/urdf/other.urdf" in message and "searched:" in message
    assert str((packages / "first").resolve()) in message and str(packages / "second") in message


def test_relative_path_and_short_forms(packages):
    urdf = resolve_path("../first/toy_description/urdf/toy.urdf", packages / "specs")
    assert urdf.is_file()
    assert resolve_path("pybullet_data:franka_panda/panda.urdf", packages).name == "panda.urdf"
    assert resolve_path("pybullet_data:kuka_iiwa/model.urdf", packages).name == "model.urdf"
    with pytest.raises(ResolveError, match="not found in pybullet_data"):
        resolve_path("pybullet_data:no_robot/robot.urdf", packages)
