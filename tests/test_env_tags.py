"""Tags on the environment (``environment.obstacles[].tags``), from spec to compiler decision.

A put or lift onto an environment surface servos on the object's pose in the surface's
frame (paper IV-B e) only when the camera sees a tag of the object and one of the
environment. Cases: the spec's checks (a good tag, a duplicate id, a misspelt key, a tag
off the obstacle's surface), the world frame of a tag at its pose, and the put decision on
one trajectory with and without a tag on the table.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from control_synth import for_world, synthetic_plan

from taskc.control.compiler import compile_bundle
from taskc.control.visibility import ENVIRONMENT, VisibilityChecker, cameras, tags
from taskc.errors import SpecError
from taskc.spec.loader import load_spec_text
from taskc.world import build_world

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "specs" / "panda_pick_place.yaml"
TABLE = """    - name: table
      shape: {type: box, size: [0.6, 1.2, 0.05]}
      pose: {position: [0.5, 0, -0.025]}
"""
#: A wide-angle wrist camera (93° across): the example's 600 px focal length sees only the
#: cube and the table it hides while the cube is held (no table tag is visible on a put).
NARROW = "intrinsics: {width: 640, height: 480, fx: 600, fy: 600, cx: 320.5, cy: 239.5}"
WIDE = NARROW.replace("fx: 600, fy: 600", "fx: 300, fy: 300")


def _tags(*entries: str) -> str:
    """A `tags:` block of the table, one tag per entry (``"{id: 7, size: 0.04, ...}"``)."""
    return "      tags:\n" + "".join(f"        - {e}\n" for e in entries)


def _tag(tag_id: int, position: str, rpy: str | None = None, size: float = 0.04) -> str:
    rotation = f", rpy: {rpy}" if rpy else ""
    return f"{{id: {tag_id}, size: {size}, pose: {{position: {position}{rotation}}}}}"


def _with_table(tag_lines: str, *, table: str = TABLE, camera: str | None = None) -> str:
    """The example spec, its table (and the table's own tags) replaced by ``table`` followed by
    ``tag_lines``."""
    text = EXAMPLE.read_text()
    assert TABLE in text
    end = text.index(TABLE) + len(TABLE)
    text = text[:end] + text[text.index("  contact_surfaces:", end):]
    text = text.replace(TABLE, table + tag_lines, 1)
    if camera is not None:
        text = text.replace(NARROW, camera, 1)
    return text


def _line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


# --------------------------------------------------------------------------- spec


def test_obstacle_tags_are_read():
    text = _with_table(_tags(_tag(7, "[0, 0.2, 0.025]")))
    document = load_spec_text(text, EXAMPLE)
    table = document.spec.environment.obstacles[0]
    assert [(t.id, t.size, t.pose.position) for t in table.tags] == [(7, 0.04, [0, 0.2, 0.025])]
    assert document.warnings == []


def test_duplicate_id_with_an_object_tag_is_an_error_at_its_position():
    text = _with_table(_tags(_tag(0, "[0, 0.2, 0.025]")))
    with pytest.raises(SpecError) as caught:
        load_spec_text(text, EXAMPLE, file="spec.yaml")
    (issue,) = [i for i in caught.value.issues if i.severity == "error"]
    assert issue.path == "environment.obstacles[0].tags[0].id"
    assert "tag id 0 is already used by `cube.tags[0]`" in issue.message
    line = _line_of(text, "- {id: 0, size: 0.04, pose: {position: [0, 0.2")
    column = text.splitlines()[line - 1].index("0,") + 1
    assert (issue.file, issue.line, issue.column) == ("spec.yaml", line, column)


def test_duplicate_id_between_two_obstacles():
    second = ("    - name: shelf\n      shape: {type: box, size: [0.2, 0.2, 0.02]}\n"
              "      pose: {position: [0.5, 0.5, 0.3]}\n"
              + _tags(_tag(7, "[0, 0, 0.01]")))
    text = _with_table(_tags(_tag(7, "[0, 0.2, 0.025]")) + second)
    with pytest.raises(SpecError) as caught:
        load_spec_text(text, EXAMPLE, file="spec.yaml")
    (issue,) = caught.value.issues
    assert issue.path == "environment.obstacles[1].tags[0].id"
    assert "already used by `env/table.tags[0]`" in issue.message
    assert issue.line == _line_of(text, "position: [0, 0, 0.01]")


def test_misspelt_tags_key_is_named_with_its_position():
    text = _with_table("      tag:\n        - {id: 7, size: 0.04}\n")
    with pytest.raises(SpecError) as caught:
        load_spec_text(text, EXAMPLE, file="spec.yaml")
    (issue,) = caught.value.issues
    assert issue.path == "environment.obstacles[0].tag"
    assert "tags" in (issue.hint or "") + issue.message
    assert (issue.line, issue.column) == (_line_of(text, "      tag:"), 7)


@pytest.mark.parametrize("position, rpy, expected", [
    ("[0, 0.2, 0.0]", None, "25 mm inside the obstacle's box"),
    ("[0, 0.2, 0.035]", None, "10 mm outside the obstacle's box"),
    ("[0, 0.2, 0.025]", "[0.5, 0, 0]", "its z axis is 29° from the face's outward normal"),
    ("[0, 0.2, -0.025]", None, "its z axis is 180° from the face's outward normal [0, 0, -1]"),
])
def test_tag_off_the_obstacle_surface_is_a_warning(position, rpy, expected):
    text = _with_table(_tags(_tag(7, position, rpy)))
    (warning,) = load_spec_text(text, EXAMPLE, file="spec.yaml").warnings
    assert warning.severity == "warning" and warning.path == "environment.obstacles[0].tags[0].pose"
    assert expected in warning.message and warning.line == _line_of(text, "id: 7")


def test_tags_on_every_face_of_a_box_need_no_warning():
    half_pi, pi = 1.5707963267948966, 3.141592653589793
    faces = [("[0.3, 0, 0]", f"[0, {half_pi}, 0]"), ("[-0.3, 0, 0]", f"[0, {-half_pi}, 0]"),
             ("[0, 0.6, 0]", f"[{-half_pi}, 0, 0]"), ("[0, -0.6, 0]", f"[{half_pi}, 0, 0]"),
             ("[0.1, 0.1, 0.025]", "[0, 0, 0.7]"), ("[0, 0, -0.025]", f"[{pi}, 0, 0]")]
    lines = _tags(*(_tag(20 + k, p, r, size=0.02) for k, (p, r) in enumerate(faces)))
    assert load_spec_text(_with_table(lines), EXAMPLE).warnings == []


# --------------------------------------------------------------------------- world


def test_world_frame_of_an_obstacle_tag(tmp_path):
    # A turned table: the tag frame is T_world_table * T_table_tag, whatever q is.
    table = TABLE.replace("pose: {position: [0.5, 0, -0.025]}",
                          "pose: {position: [0.5, 0.1, -0.025], rpy: [0, 0, 0.3]}")
    spec = tmp_path / "spec.yaml"
    spec.write_text(_with_table(_tags(_tag(7, "[0.1, 0.2, 0.025]", "[0, 0, 0.5]")), table=table))
    world = build_world(spec)
    expected = (pin.SE3(pin.rpy.rpyToMatrix(0, 0, 0.3), np.array([0.5, 0.1, -0.025]))
                * pin.SE3(pin.rpy.rpyToMatrix(0, 0, 0.5), np.array([0.1, 0.2, 0.025])))
    frame = world.model.frames[world.model.getFrameId("env/table/tag7")]
    assert frame.parentJoint == 0  # on the universe: static
    for q in (world.initial_configuration(), world.random_configuration(np.random.default_rng(3))):
        assert world.frame_pose(q, "env/table/tag7").isApprox(expected, 1e-12)
    (info,) = tags(world)[ENVIRONMENT]
    assert (info.carrier, info.tag_id, info.name) == ("env/table", 7, "env/table/tag7")
    assert info.size == 0.04
    carried = {world.collision_model.geometryObjects[i].name for i in info.carrier_geometries}
    assert carried == {"env/table/base_link_0"}


# --------------------------------------------------------------------------- compiler


@pytest.fixture(scope="module")
def put_cases(tmp_path_factory):
    """The wide-angle camera on one hand-made trajectory, with and without a tag beside the goal."""
    directory = tmp_path_factory.mktemp("env_tags")
    worlds = {}
    for name, lines in (("without", ""), ("with", _tags(_tag(7, "[-0.02, 0.21, 0.025]")))):
        spec = directory / f"{name}.yaml"
        spec.write_text(_with_table(lines, camera=WIDE))
        worlds[name] = build_world(spec)
    return worlds, synthetic_plan(worlds["without"])


def _segment(plan, world, kind):
    bundle = compile_bundle(for_world(plan, world), world=world)
    return next(s for s in bundle.segments if s.kind == kind)


def test_put_without_a_table_tag_uses_kinematics(put_cases):
    worlds, plan = put_cases
    put = _segment(plan, worlds["without"], "put")
    assert put.visual_servoing.used is False
    reason = put.visual_servoing.reason
    assert "no visual feature (tag) on the environment (surface `env/table_top`)" in reason
    task = next(t for t in put.tasks if t.type == "relative_pose")
    assert task.measurement == "kinematics"
    assert "env/table_top pose (world model)" in task.measured_inputs


def test_put_with_a_visible_table_tag_servos(put_cases):
    worlds, plan = put_cases
    put = _segment(plan, worlds["with"], "put")
    assert put.visual_servoing.used is True, put.visual_servoing.reason
    reason = put.visual_servoing.reason
    # the held cube's side facing the camera (its top is under the hand)
    assert "cube/tag11, env/table/tag7 predicted visible from panda/wrist_camera on 100%" in reason
    task = next(t for t in put.tasks if t.type == "relative_pose")
    assert task.relation == "object_in_surface" and task.frame_a.name == "env/table_top"
    assert task.measurement == "vision"
    assert "env/table/tag7 pose in panda/wrist_camera (vision)" in task.measured_inputs
    assert "cube/tag0 pose in panda/wrist_camera (vision)" in task.measured_inputs


def test_the_table_never_occludes_its_own_tag(tmp_path, put_cases):
    # A tag 3 mm into the table top (within the validator's tolerance): the lines of sight to
    # it cross the table's box, which carries it and so is not an occluder of it.
    _, plan = put_cases
    spec = tmp_path / "spec.yaml"
    spec.write_text(_with_table(_tags(_tag(7, "[-0.02, 0.21, 0.022]")), camera=WIDE))
    world = build_world(spec)
    camera, (tag,) = cameras(world)["panda"], tags(world)[ENVIRONMENT]
    checker = VisibilityChecker(world)
    q = next(s for s in plan.segments if s.kind == "put").q[-1]
    assert checker.view(q, camera, tag).visible
    unstuck = dataclasses.replace(tag, carrier_geometries=())
    assert checker.view(q, camera, unstuck).reason == \
        "env/table/tag7 is occluded from panda/wrist_camera by env/table/base_link_0"


def test_put_with_a_table_tag_out_of_view_falls_back(tmp_path, put_cases):
    _, plan = put_cases
    spec = tmp_path / "spec.yaml"  # the tag at the far end of the table
    spec.write_text(_with_table(_tags(_tag(7, "[0.25, -0.55, 0.025]")), camera=WIDE))
    world = build_world(spec)
    put = _segment(plan, world, "put")
    assert put.visual_servoing.used is False
    reason = put.visual_servoing.reason
    assert "env/table/tag7" in reason and "out of the frustum" in reason


def test_dual_arm_example_servos_put_and_lift_on_the_table_tags(real_plans):
    """The example's table carries tags (paper): its real plan's lift and put run on vision."""
    planned = real_plans["dual_panda_box_flip"]
    assert planned is not None, "the dual-arm example did not plan at seed 0"
    world, graph, plan = planned
    bundle = compile_bundle(plan, graph, world=world)
    support = [s for s in bundle.segments if s.kind in ("lift", "put")]
    assert support
    for segment in support:
        reason = segment.visual_servoing.reason
        assert segment.visual_servoing.used is True, (segment.index, reason)
        assert "env/table/tag" in reason and "box/tag" in reason


def test_runtime_estimator_knows_the_table_tags(real_plans):
    """The runtime's estimation takes `env/<obstacle>/tag<id>` frames as environment tags (fixed in
    the world), which locate the camera when seen beside an object's tag."""
    from taskc.run.estimation import Estimator

    world, graph, _ = real_plans["dual_panda_box_flip"]
    estimator = Estimator(world, graph, np.arange(world.nq))
    q = world.initial_configuration()
    for tag_id in (20, 21, 22):
        owner = estimator.owners[tag_id]
        assert owner.object is None
        assert owner.T_owner_tag.isApprox(world.frame_pose(q, f"env/table/tag{tag_id}"), 1e-12)
    assert {estimator.owners[i].object for i in range(10, 16)} == {"box"}
