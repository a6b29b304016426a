"""The loader's library API: example specs, the text entry point, and geometry helpers."""

from __future__ import annotations

from pathlib import Path

import pytest

from taskc.errors import SpecError
from taskc.spec.loader import load_spec, load_spec_text
from taskc.spec.polygons import polygon_problem

ROOT = Path(__file__).resolve().parent.parent
PICK_PLACE = ROOT / "specs" / "panda_pick_place.yaml"
BOX_FLIP = ROOT / "specs" / "dual_panda_box_flip.yaml"


@pytest.mark.parametrize("spec", [PICK_PLACE, BOX_FLIP], ids=lambda p: p.name)
def test_example_specs_load_without_warnings(spec):
    document = load_spec(spec)
    assert document.warnings == []
    assert document.path == spec.resolve()
    assert document.base_dir == spec.resolve().parent


def test_box_flip_spec_describes_the_experiment():
    spec = load_spec(BOX_FLIP).spec
    assert [r.name for r in spec.robots] == ["left", "right"]
    assert all(r.urdf == "pybullet_data:franka_panda/panda.urdf" for r in spec.robots)
    assert {r.base_pose.position[1] for r in spec.robots} == {-0.55, 0.55}
    (box,) = spec.objects
    assert box.shape.size == [0.06, 0.06, 0.12] and box.mass == 0.2
    assert len(box.handles) >= 4 and len(box.tags) >= 4
    assert {s.name for s in box.contact_surfaces} == {"bottom", "top"}
    assert set(spec.task.initial.robots) == {"left", "right"}
    assert spec.task.initial.objects["box"].pose.quaternion() == [0.0, 0.0, 0.0, 1.0]
    assert spec.task.goal.objects["box"].pose.quaternion() == [1.0, 0.0, 0.0, 0.0]  # pi about x


def test_load_spec_text_reports_every_model_error_at_once():
    text = PICK_PLACE.read_text().replace("mass: 0.1", "mass: -1").replace("clearance: 0.05", "clearance: x")
    with pytest.raises(SpecError) as caught:
        load_spec_text(text, PICK_PLACE, file="edited.yaml")
    issues = caught.value.issues
    assert [(i.path, i.file) for i in issues] == [
        ("robots[0].grippers[0].clearance", "edited.yaml"), ("objects[0].mass", "edited.yaml")]
    assert "must be > 0, got -1" in str(caught.value)


def test_cross_check_errors_are_all_reported():
    camera = "name: wrist_camera\n      link: "
    text = (PICK_PLACE.read_text().replace(camera + "panda_hand", camera + "nowhere")
            .replace("cube: {pose: {position: [0.45, 0.15", "ball: {pose: {position: [0.45, 0.15"))
    with pytest.raises(SpecError) as caught:
        load_spec_text(text, PICK_PLACE)
    assert [i.path for i in caught.value.issues] == ["robots[0].camera.link", "task.goal.objects.ball"]


def test_relative_paths_resolve_from_the_spec_directory(tmp_path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "cube.stl").write_text("solid cube\nendsolid cube\n")
    text = PICK_PLACE.read_text().replace("shape: {type: box, size: [0.05, 0.05, 0.05]}",
                                          "shape: {type: mesh, file: meshes/cube.stl}")
    assert load_spec_text(text, tmp_path / "spec.yaml").spec.objects[0].shape.file == "meshes/cube.stl"
    with pytest.raises(SpecError):
        load_spec_text(text, PICK_PLACE)


SQUARE = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]


@pytest.mark.parametrize("polygon, problem", [
    (SQUARE, None),
    (SQUARE[::-1], None),  # clockwise: a valid polygon whose normal points down
    ([[0, 0, 0], [1, 0, 0], [0, 1, 1]], None),  # a tilted triangle is planar
    ([[0, 0, 0], [1, 0, 0], [1, 0, 0], [0, 1, 0]], "repeats"),
    ([[0, 0, 0], [1, 0, 0], [2, 0, 0]], "degenerate"),
    ([[0, 0, 0], [2, 0, 0], [1, 0.2, 0], [2, 2, 0], [0, 2, 0]], "not convex"),
    ([[0, 0, 0], [1, 0, 0], [1, 1, 1e-5], [0, 1, 0]], "not planar"),
    ([[0, 0, 0], [1, 0, 0], [1, 1, 1e-7], [0, 1, 0]], None),  # within the 1e-6 tolerance
    # a pentagram: every turn goes the same way, but it winds twice
    ([[0, 1, 0], [0.588, -0.809, 0], [-0.951, 0.309, 0], [0.951, 0.309, 0], [-0.588, -0.809, 0]], "not simple"),
])
def test_polygon_checks(polygon, problem):
    found = polygon_problem(polygon)
    if problem is None:
        assert found is None
    else:
        assert found is not None and problem in found[0]


def test_minimal_example_of_the_reference_is_valid():
    reference = (ROOT / "docs" / "spec-reference.md").read_text()
    example = reference.split("## A minimal spec", 1)[1].split("```yaml\n", 1)[1].split("```", 1)[0]
    document = load_spec_text(example, ROOT / "docs" / "minimal.yaml")
    assert document.warnings == []
    assert document.spec.name == "minimal_pick_place"
