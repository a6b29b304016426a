"""Language keys HPP's benchmark scenes need: joint limits, package_dirs of objects and obstacles."""

from __future__ import annotations

import sysconfig
from pathlib import Path

import numpy as np
import pytest

from taskc.errors import SpecError
from taskc.spec.loader import load_spec, load_spec_text

ROOT = Path(__file__).resolve().parent.parent
PICK_PLACE = ROOT / "specs" / "panda_pick_place.yaml"
UR3 = ROOT / "specs" / "hpp_benchmark" / "ur3_spheres.yaml"
needs_hpp_environments = pytest.mark.skipif(
    not (Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "hpp_environments").is_dir(),
    reason="needs hpp-environments (pip install 'taskc[hpp]')")
LOCKED = "locked_joints: {panda_finger_joint1: 0.04, panda_finger_joint2: 0.04}"


def _with_limits(limits: str) -> str:
    text = PICK_PLACE.read_text()
    assert LOCKED in text
    return text.replace(LOCKED, LOCKED + "\n    joint_limits: " + limits)


def _issues(text: str, base: Path = PICK_PLACE):
    with pytest.raises(SpecError) as caught:
        load_spec_text(text, base, file="edited.yaml")
    return [i for i in caught.value.issues if i.severity == "error"]


def test_joint_limits_narrow_what_the_task_may_use():
    # panda_joint4 starts at -2.356 in the example: narrowing its limits above that is an error
    issues = _issues(_with_limits("{panda_joint4: [-2.0, -0.1]}"))
    assert [i.path for i in issues][0] == "task.initial.robots.panda.panda_joint4"
    assert {i.path for i in issues} <= {"task.initial.robots.panda.panda_joint4", "task.goal.robots.panda.panda_joint4"}
    assert "outside the limits of joint `panda_joint4` [-2, -0.1]" in issues[0].message
    assert load_spec_text(_with_limits("{panda_joint4: [-2.5, -0.1]}"), PICK_PLACE).warnings == []


def test_joint_limits_name_movable_joints_in_order():
    issues = _issues(_with_limits("{panda_jiont4: [-2.5, -0.1], panda_joint1: [1.0, -1.0]}"))
    by_path = {i.path: i for i in issues}
    typo = by_path["robots[0].joint_limits.panda_jiont4"]
    assert "not in the URDF" in typo.message and "panda_joint4" in typo.hint
    assert typo.line is not None and typo.column is not None
    reversed_ = by_path["robots[0].joint_limits.panda_joint1"]
    assert "lower 1 is not below upper -1" in reversed_.message


def test_joint_limits_wider_than_the_urdf_warn():
    document = load_spec_text(_with_limits("{panda_joint1: [-3.0, 4.0]}"), PICK_PLACE)
    (warning,) = document.warnings
    assert warning.path == "robots[0].joint_limits.panda_joint1" and "wider" in warning.message


def test_joint_limits_need_two_values():
    (issue,) = _issues(_with_limits("{panda_joint1: [-3.0]}"))
    assert issue.path.startswith("robots[0].joint_limits.panda_joint1")


@needs_hpp_environments
def test_the_world_plans_within_the_spec_limits():
    from taskc.world import build_world

    world = build_world(UR3)
    names = world.q_names
    pan = names.index("ur3/shoulder_pan_joint")
    lift = names.index("ur3/shoulder_lift_joint")
    assert world.model.upperPositionLimit[pan] == 4.0
    assert world.model.upperPositionLimit[lift] == 0.0
    assert world.model.lowerPositionLimit[lift] == pytest.approx(-3.141592653589793)
    # sampling keeps the planner's joint-limit margin inside the spec's limits
    margin = world.spec.planner.joint_limit_margin
    assert world.lower[lift] == pytest.approx(-3.141592653589793 + margin)


@needs_hpp_environments
def test_object_package_dirs_resolve_its_urdf(tmp_path):
    package = tmp_path / "pkgs" / "my_objects" / "urdf"
    package.mkdir(parents=True)
    (package / "ball.urdf").write_text(
        '<robot name="ball"><link name="base_link"><collision><geometry><sphere radius="0.02"/>'
        "</geometry></collision></link></robot>")
    text = UR3.read_text().replace("package://hpp_environments/urdf/construction_set/sphere.urdf",
                                   "package://my_objects/urdf/ball.urdf", 1)
    issues = _issues(text, tmp_path / "spec.yaml")
    assert [i.path for i in issues] == ["objects[0].urdf"]
    assert "not found; searched" in issues[0].message
    fixed = text.replace("urdf: package://my_objects/urdf/ball.urdf",
                         "urdf: package://my_objects/urdf/ball.urdf\n    package_dirs: [pkgs]", 1)
    (tmp_path / "spec.yaml").write_text(fixed)
    assert load_spec(tmp_path / "spec.yaml").spec.objects[0].package_dirs == ["pkgs"]


def test_package_dirs_on_a_shape_warn():
    text = PICK_PLACE.read_text().replace("shape: {type: box, size: [0.05, 0.05, 0.05]}",
                                          "shape: {type: box, size: [0.05, 0.05, 0.05]}\n    package_dirs: [x]", 1)
    (warning,) = load_spec_text(text, PICK_PLACE).warnings
    assert warning.path == "objects[0].package_dirs"


@pytest.mark.parametrize("x, refused", [(0.78, True), (0.77, True), (0.76, False), (0.45, False)])
def test_validate_refuses_a_placement_too_close_to_the_edge_as_graph_does(x, refused):
    # the 5 cm cube's face has radius 0.0354: its centre must stay that far inside x <= 0.8
    text = PICK_PLACE.read_text().replace("cube: {pose: {position: [0.45, 0.15, 0.025]}}",
                                          f"cube: {{pose: {{position: [{x}, 0.15, 0.025]}}}}")
    if not refused:
        load_spec_text(text, PICK_PLACE)
        return
    (issue,) = _issues(text)
    assert issue.path == "task.goal.objects.cube.pose.position" and issue.line is not None
    assert "too close to the edge" in issue.message and "stay 0.03536 m" in issue.message


@pytest.mark.parametrize("x, refused", [(0.78, True), (0.77, True), (0.76, False)])
def test_graph_refuses_what_validate_refuses(x, refused):
    import pinocchio as pin

    from taskc.graph import GraphError, _check_placements, build_graph
    from taskc.world import build_world

    world = build_world(PICK_PLACE)
    graph = build_graph(world, prune=False)
    q = world.initial_configuration()
    world.set_object_pose(q, "cube", pin.SE3(np.eye(3), np.array([x, 0.15, 0.025])))
    tolerance = max(graph.threshold, world.spec.task.goal.position_tolerance)
    if refused:
        with pytest.raises(GraphError, match="outside the support polygon shrunk"):
            _check_placements(graph, q, ["cube"], "goal", tolerance)
    else:
        _check_placements(graph, q, ["cube"], "goal", tolerance)


def test_a_placement_on_no_surface_is_left_to_the_graph():
    text = PICK_PLACE.read_text().replace("cube: {pose: {position: [0.45, 0.15, 0.025]}}",
                                          "cube: {pose: {position: [0.45, 0.15, 0.3]}}")
    assert load_spec_text(text, PICK_PLACE).warnings == []


BAXTER = ROOT / "specs" / "hpp_benchmark" / "baxter_boxes.yaml"
BALL_URDF = ('<robot name="ball"><link name="base_link"><collision><geometry><sphere radius="0.02"/>'
             "</geometry></collision></link></robot>")
BALL_SRDF = """<robot name="ball">
  <handle name="top" clearance="0.03">
    <position>0 0 0.02 0.7071067811865476 0 0.7071067811865476 0</position>
    <link name="{link}"/>
    <mask>true true true false true true</mask>
  </handle>
  <contact name="bottom">
    <link name="base_link"/>
    <point>-0.01 -0.01 -0.02  -0.01 0.01 -0.02  0.01 0.01 -0.02  0.01 -0.01 -0.02</point>
    <shape>4 0 1 2 3</shape>
  </contact>
</robot>
"""


def _ball_spec(tmp_path, link="base_link", extra=""):
    (tmp_path / "ball.urdf").write_text(BALL_URDF)
    (tmp_path / "ball.srdf").write_text(BALL_SRDF.format(link=link))
    text = UR3.read_text()
    start, end = text.index("  - name: sphere0\n"), text.index("environment:")
    objects = ("  - name: sphere0\n    urdf: ball.urdf\n    srdf: ball.srdf\n" + extra
               + "  - name: sphere1\n    urdf: ball.urdf\n    srdf: ball.srdf\n\n")
    spec = tmp_path / "spec.yaml"
    spec.write_text(text[:start] + objects + text[end:])
    return spec


@needs_hpp_environments
def test_handles_and_contacts_come_from_the_srdf_as_hpp_reads_them(tmp_path):
    (ball, _) = load_spec(_ball_spec(tmp_path)).spec.objects
    (handle,) = ball.handles
    assert handle.name == "top" and handle.clearance == 0.03
    assert handle.pose.position == [0, 0, 0.02]
    assert handle.pose.orientation == pytest.approx([0, 0.7071067811865476, 0, 0.7071067811865476])  # w last
    assert handle.mask == [True, True, True, False, True, True]
    (bottom,) = ball.contact_surfaces
    assert bottom.name == "bottom" and bottom.polygon[1] == [-0.01, 0.01, -0.02]


@needs_hpp_environments
def test_the_baxter_box_srdf_gives_handle2_and_two_polygons():
    box = load_spec(BAXTER).spec.objects[0]
    assert [h.name for h in box.handles] == ["handle2"]  # srdf_handles: [handle2]
    assert box.handles[0].pose.quaternion() == pytest.approx([0, 0.7071067811865476, 0.7071067811865476, 0])
    assert [s.name for s in box.contact_surfaces] == ["box_surface_0", "box_surface_1"]
    assert {p[0] for p in box.contact_surfaces[0].polygon} == {-0.015}
    assert {p[0] for p in box.contact_surfaces[1].polygon} == {0.015}


@needs_hpp_environments
def test_a_handle_written_in_the_spec_replaces_the_srdf_one(tmp_path):
    extra = "    handles:\n      - {name: top, clearance: 0.01}\n"
    (ball, _) = load_spec(_ball_spec(tmp_path, extra=extra)).spec.objects
    assert [(h.name, h.clearance, h.mask) for h in ball.handles] == [("top", 0.01, [True] * 6)]


@needs_hpp_environments
def test_srdf_errors_are_positioned(tmp_path):
    with pytest.raises(SpecError) as caught:
        load_spec(_ball_spec(tmp_path, link="finger"))
    (issue,) = [i for i in caught.value.issues if i.severity == "error"][:1]
    assert issue.path == "objects[0].srdf" and issue.line is not None
    assert "on link `finger`, not on the object's root link `base_link`" in issue.message
    with pytest.raises(SpecError) as caught:
        load_spec(_ball_spec(tmp_path, extra="    srdf_handles: [tpo]\n"))
    (issue,) = [i for i in caught.value.issues if i.severity == "error"]
    assert issue.path == "objects[0].srdf_handles[0]" and "no handle `tpo`" in issue.message
    assert "top" in issue.hint


def test_srdf_needs_a_urdf():
    text = PICK_PLACE.read_text().replace("shape: {type: box, size: [0.05, 0.05, 0.05]}",
                                          "shape: {type: box, size: [0.05, 0.05, 0.05]}\n    srdf: box.srdf", 1)
    (issue,) = _issues(text)
    assert issue.path.startswith("objects[0]") and "give `urdf` too" in issue.message


CABINET = """<robot name="cabinet">
  <link name="body"><collision><origin xyz="0 0 0.2"/><geometry><box size="0.4 0.4 0.4"/></geometry>
  </collision></link>
  <link name="drawer"><collision><origin xyz="0 0 0.3"/><geometry><box size="0.3 0.3 0.1"/></geometry>
  </collision></link>
  <joint name="drawer_joint" type="prismatic"><parent link="body"/><child link="drawer"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="0.3" effort="1" velocity="1"/></joint>
</robot>
"""


def _cabinet_spec(tmp_path, joints: str) -> Path:
    (tmp_path / "cabinet.urdf").write_text(CABINET)
    text = PICK_PLACE.read_text().replace("../schemas/", str(ROOT / "schemas") + "/")
    anchor = "environment:\n  obstacles:\n"
    assert anchor in text
    cabinet = f"    - name: cabinet\n      urdf: cabinet.urdf\n      pose: {{position: [-0.6, 0.6, 0]}}\n{joints}"
    spec = tmp_path / "spec.yaml"
    spec.write_text(text.replace(anchor, anchor + cabinet, 1))
    return spec


def test_a_jointed_obstacle_is_held_at_its_joint_values(tmp_path):
    from taskc.world import build_world

    world = build_world(_cabinet_spec(tmp_path, "      joints: {drawer_joint: 0.2}\n"))
    assert world.model.nq == build_world(PICK_PLACE).model.nq  # no joint of the cabinet is planned
    (drawer,) = [g for g in world.collision_model.geometryObjects if "drawer" in g.name]
    assert drawer.placement.translation == pytest.approx([-0.6 + 0.2, 0.6, 0.3])


def test_obstacle_joint_values_are_checked_against_its_urdf(tmp_path):
    for joints, message in (("      joints: {drawer_jiont: 0.2}\n", "not in the URDF"),
                            ("      joints: {drawer_joint: 0.5}\n", "outside the limits")):
        with pytest.raises(SpecError) as caught:
            load_spec(_cabinet_spec(tmp_path, joints))
        (issue,) = [i for i in caught.value.issues if i.severity == "error"]
        assert issue.path.startswith("environment.obstacles[0].joints.drawer_")
        assert message in issue.message and issue.line is not None


TABLE_TOP = "polygon: [[0.2, -0.6, 0], [0.8, -0.6, 0], [0.8, 0.6, 0], [0.2, 0.6, 0]]"
TWO_HALVES = ("polygons: [[[0.2, -0.6, 0], [0.8, -0.6, 0], [0.8, 0, 0], [0.2, 0, 0]],\n"
              "                 [[0.2, 0, 0], [0.8, 0, 0], [0.8, 0.6, 0], [0.2, 0.6, 0]]]")


def test_a_surface_of_several_polygons_is_one_surface_per_polygon(tmp_path):
    from taskc.graph import build_graph
    from taskc.world import build_world

    text = PICK_PLACE.read_text()
    assert TABLE_TOP in text
    spec = tmp_path / "halves.yaml"
    spec.write_text(text.replace(TABLE_TOP, TWO_HALVES).replace("../schemas/", str(ROOT / "schemas") + "/"))
    surfaces = load_spec(spec).spec.environment.contact_surfaces
    assert [s.name for s in surfaces] == ["table_top_0", "table_top_1"]
    graph = build_graph(build_world(spec), prune=False)
    pairs = {p.support_surface for p in graph.constraints["place_cube"].pairs}
    assert pairs == {"env/table_top_0", "env/table_top_1"}


def test_each_polygon_of_a_surface_is_checked_at_its_position():
    bad = TWO_HALVES.replace("[0.8, 0.6, 0], [0.2, 0.6, 0]]]", "[0.8, 0, 0], [0.2, 0.6, 0]]]")
    issue = _issues(PICK_PLACE.read_text().replace(TABLE_TOP, bad))[0]  # then: the goal is on no half
    assert issue.path == "environment.contact_surfaces[0].polygons[1]" and issue.line is not None
    assert "repeats" in issue.message
    (issue,) = _issues(PICK_PLACE.read_text().replace(TABLE_TOP, TABLE_TOP + "\n      " + TWO_HALVES))
    assert "exactly one of `polygon` or `polygons`" in issue.message


def _weighted_spec(tmp_path, rules: str) -> Path:
    text = PICK_PLACE.read_text().replace("../schemas/", str(ROOT / "schemas") + "/")
    assert text.endswith("planner:\n  seed: 0\n  timeout_s: 60\n")
    spec = tmp_path / "weights.yaml"
    spec.write_text(text + "  transition_weights:\n" + rules)
    return spec


def test_transition_weights_set_what_the_planner_samples(tmp_path):
    from taskc.graph import build_graph
    from taskc.world import build_world

    rules = ('    - {transitions: ["panda/gripper > cube/top_x \\\\| f"], weight: 5}\n'
             '    - {transitions: ["Loop \\\\| f"], weight: 2}\n'
             '    - {transitions: ["panda/gripper > cube/top_x \\\\| f_12"], weight: 0.5}\n')
    graph = build_graph(build_world(_weighted_spec(tmp_path, rules)), prune=False)
    weights = {name: t.weight for name, t in graph.transitions.items()}
    assert weights["Loop | f"] == 2.0
    assert weights["panda/gripper > cube/top_x | f_01"] == 5.0  # the HPP edge's name covers its pieces
    assert weights["panda/gripper > cube/top_x | f_12"] == 0.5  # the last matching rule decides
    assert weights["Loop | 0-0"] == 0.0  # loops keep 0 unless a rule names them


def test_transition_weight_patterns_are_checked(tmp_path):
    from taskc.errors import GraphError
    from taskc.graph import build_graph
    from taskc.world import build_world

    with pytest.raises(SpecError) as caught:
        load_spec(_weighted_spec(tmp_path, '    - {transitions: ["Loop (f"], weight: 1}\n'))
    (issue,) = caught.value.issues
    assert issue.path == "planner.transition_weights[0].transitions[0]" and issue.line is not None
    with pytest.raises(GraphError, match=r"weights.yaml:\d+:\d+: .*'Lop .* matches no transition"):
        build_graph(build_world(_weighted_spec(tmp_path, '    - {transitions: ["Lop \\\\| f"], weight: 1}\n')))


def test_the_attribute_form_of_an_srdf_handle(tmp_path):
    from taskc.spec.srdf import read_object_srdf

    srdf = tmp_path / "box.srdf"
    srdf.write_text('<robot name="box"><handle name="handle" clearance="0.025" approaching_direction="0 0 1">'
                    '<position xyz="0 0 0.01" wxyz="0 0 1 0"/><link name="base_link"/></handle></robot>')
    (handle,), contacts = read_object_srdf(srdf, "base_link")
    assert contacts == [] and handle.approach_axis == [0, 0, 1]
    assert handle.pose.position == [0, 0, 0.01] and handle.pose.orientation == [0, 1, 0, 0]  # pi about y
