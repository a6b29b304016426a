"""A mobile base (`base: planar`): the world's planar root, its limits and sampling, the
spec's positioned errors, pair selection with locked or moving bases, and a plan that drives
the base through planning, `taskc check` and `taskc compile` (the runtimes refuse it)."""

from __future__ import annotations

import math
import sysconfig
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from taskc.errors import SpecError
from taskc.spec.loader import load_spec_text
from taskc.world import build_world
from taskc.world.world import PLANAR_RANGE, PLANAR_VELOCITY

ROOT = Path(__file__).resolve().parent.parent
MOBILE = ROOT / "specs" / "mobile" / "mobile_panda.yaml"
ERD = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data"
needs_erd = pytest.mark.skipif(not ERD.is_dir(), reason="needs example-robot-data (pip install 'taskc[robots]')")
BASE_LINE = "    base_pose: {position: [0, 0, 0]}\n"


def _mobile(replace_base: str = BASE_LINE) -> str:
    text = MOBILE.read_text()
    assert BASE_LINE in text
    return text.replace(BASE_LINE, replace_base)


def _world(text: str):
    return build_world(load_spec_text(text, MOBILE, file="mobile.yaml"))


def _errors(text: str):
    with pytest.raises(SpecError) as caught:
        load_spec_text(text, MOBILE, file="mobile.yaml")
    return {i.path: i for i in caught.value.issues if i.severity == "error"}


def test_a_planar_base_is_the_robots_root_joint_at_its_base_pose():
    world = _world(_mobile("    base_pose: {position: [0.5, -0.2, 0.1], rpy: [0, 0, 0.3]}\n"))
    model = world.model
    root = model.getJointId("panda/root_joint")
    assert model.joints[root].shortname() == "JointModelPlanar"
    info = world.planar_bases["panda"]
    assert (info.q_slice, info.v_slice, info.locked) == (slice(0, 4), slice(0, 3), False)
    assert world.q_names[:4] == [f"panda/root_joint:{s}" for s in ("x", "y", "cos", "sin")]
    assert world.robot_joint_names["panda"][:4] == ["root_joint:x", "root_joint:y", "root_joint:cos", "root_joint:sin"]
    assert len(world.robot_joint_names["panda"]) == len(world.robot_q["panda"])
    q = world.initial_configuration()
    np.testing.assert_allclose(q[:4], [0.5, -0.2, math.cos(0.3), math.sin(0.3)])
    # the base link sits at base_pose: x, y, yaw from the joint, the height from its placement
    link = world.frame_pose(q, "panda/panda_link0")
    expected = pin.SE3(pin.rpy.rpyToMatrix(0, 0, 0.3), np.array([0.5, -0.2, 0.1]))
    assert np.allclose(link.homogeneous, expected.homogeneous)
    # x, y within base_pose +- PLANAR_RANGE, the unit complex number within [-1, 1]; velocity limits
    np.testing.assert_allclose(model.lowerPositionLimit[:4], [0.5 - PLANAR_RANGE, -0.2 - PLANAR_RANGE, -1, -1])
    np.testing.assert_allclose(model.upperPositionLimit[:4], [0.5 + PLANAR_RANGE, -0.2 + PLANAR_RANGE, 1, 1])
    np.testing.assert_allclose(model.velocityLimit[:3], [PLANAR_VELOCITY[0]] * 2 + [PLANAR_VELOCITY[1]])
    assert world.active_v[:3].all()


def test_samples_turn_the_base_all_the_way_round_and_stay_on_the_circle():
    world = _world(_mobile())
    rng = np.random.default_rng(3)
    yaws = []
    for _ in range(200):
        q = world.random_configuration(rng)
        assert pin.isNormalized(world.model, q)
        assert world.within_limits(q)
        yaws.append(math.atan2(q[3], q[2]))
    assert min(yaws) < -3.0 and max(yaws) > 3.0
    # a perturbation off the circle is put back by clamp (and normalize_unit_complex)
    q = world.initial_configuration()
    q[2:4] = [1.3, 0.4]
    assert pin.isNormalized(world.model, world.clamp(q))


def test_yaw_wraps_in_distances_and_interpolation():
    """Across yaw = +-pi the Lie-group operations take the short way round (0.2 rad, not 2 pi - 0.2)."""
    world = _world(_mobile())
    from taskc.plan.validation import MotionMetric

    qa, qb = world.initial_configuration(), world.initial_configuration()
    qa[2:4] = math.cos(math.pi - 0.1), math.sin(math.pi - 0.1)
    qb[2:4] = math.cos(-math.pi + 0.1), math.sin(-math.pi + 0.1)
    step = pin.difference(world.model, qa, qb)
    assert step[2] == pytest.approx(0.2) and np.allclose(step[:2], 0)
    middle = pin.interpolate(world.model, qa, qb, 0.5)
    np.testing.assert_allclose(middle[2:4], [-1.0, 0.0], atol=1e-12)  # yaw pi, not 0
    metric = MotionMetric(world)
    assert metric.distance(qa, qb) == pytest.approx(0.2 * metric.weights[2])


def test_base_bounds_limit_x_and_y():
    world = _world(_mobile(BASE_LINE + "    base_bounds: [[-1.5, 1.0], [-0.3, 0.4]]\n"))
    np.testing.assert_allclose(world.model.lowerPositionLimit[:2], [-1.5, -0.3])
    np.testing.assert_allclose(world.model.upperPositionLimit[:2], [1.0, 0.4])
    rng = np.random.default_rng(0)
    samples = np.array([world.random_configuration(rng)[:2] for _ in range(100)])
    assert samples.min(axis=0).tolist() >= [-1.5, -0.3] and samples.max(axis=0).tolist() <= [1.0, 0.4]


def test_a_locked_base_holds_at_base_pose_and_its_rigid_pairs_are_dropped():
    moving = _world(_mobile())
    world = _world(_mobile("    base_pose: {position: [0.2, 0.1, 0], rpy: [0, 0, 1.0]}\n    base_locked: true\n"))
    assert world.planar_bases["panda"].locked
    assert not world.active_v[:3].any() and world.active_v[3:10].all()
    expected = [0.2, 0.1, math.cos(1.0), math.sin(1.0)]
    np.testing.assert_allclose([world.locked_q[i] for i in range(4)], expected)
    np.testing.assert_allclose(world.random_configuration(np.random.default_rng(0))[:4], expected)
    # panda_link0 cannot move with respect to the table any more: the pair is rigid and dropped
    assert moving.pair_report["rigid"] == 0 and world.pair_report["rigid"] >= 1
    names = {(world.collision_model.geometryObjects[p.first].name, world.collision_model.geometryObjects[p.second].name)
             for p in world.collision_model.collisionPairs}
    assert not any("panda_link0" in a + b and "side_table" in a + b for a, b in names)


def test_pairs_beyond_a_bodys_reach_are_dropped_and_can_never_collide():
    far_box = ("    - name: far_box\n      shape: {type: box, size: [0.2, 0.2, 0.2]}\n"
               "      pose: {position: [3.2, -1.5, 0.5]}\n")
    text = _mobile().replace("  contact_surfaces:\n    - name: side_table_top", far_box +
                             "  contact_surfaces:\n    - name: side_table_top")
    locked = _world(text.replace(BASE_LINE, BASE_LINE + "    base_locked: true\n"))
    moving = _world(text.replace(BASE_LINE, BASE_LINE + "    base_bounds: [[-1, 3], [-1, 1]]\n"))

    def far_pairs(world):
        geoms = world.collision_model.geometryObjects
        return {(geoms[p.first].name, geoms[p.second].name) for p in world.collision_model.collisionPairs
                if "far_box" in geoms[p.first].name + geoms[p.second].name}

    # the cube may be carried anywhere: its pair stays; the robot's bodies are out of reach
    assert far_pairs(locked) == {("cube/base_link_0", "env/far_box/base_link_0")}
    assert locked.pair_report["beyond_reach"] >= 9
    assert len(far_pairs(moving)) == len(far_pairs(locked)) + locked.pair_report["beyond_reach"]  # it may drive there
    # what the bound proves: no configuration of the locked robot brings a body within 5 cm of it
    model, collision = locked.model, locked.collision_model.copy()
    box = next(i for i, g in enumerate(collision.geometryObjects) if g.name.startswith("env/far_box"))
    collision.removeAllCollisionPairs()
    for i, g in enumerate(collision.geometryObjects):
        if g.name.startswith("panda/"):
            collision.addCollisionPair(pin.CollisionPair(i, box))
    data, geometry_data = model.createData(), pin.GeometryData(collision)
    rng = np.random.default_rng(1)
    for _ in range(50):
        pin.computeDistances(model, data, collision, geometry_data, locked.random_configuration(rng))
        assert min(r.min_distance for r in geometry_data.distanceResults) > 0.05


def test_planar_base_spec_errors_are_positioned():
    tilted = _errors(_mobile("    base_pose: {position: [0, 0, 0], rpy: [0.2, 0, 0]}\n"))
    issue = tilted["robots[0].base_pose.orientation"]
    assert "turns about the vertical only" in issue.message and issue.line is not None
    legged = _errors(_mobile(BASE_LINE + "    feet: [panda_link0]\n"))
    assert "planar base rolls" in legged["robots[0].feet"].message
    ranges = _errors(_mobile(BASE_LINE + "    base_bounds: [[-1, 1], [-1, 1], [0, 1]]\n"))
    assert "[[x_min, x_max], [y_min, y_max]]: 3 ranges" in ranges["robots[0].base_bounds"].message
    outside = _errors(_mobile(BASE_LINE + "    base_bounds: [[0.5, 1], [-1, 1]]\n"))
    assert "starts at x = 0, outside its base_bounds [0.5, 1]" in outside["robots[0].base_pose.position"].message
    fixed = MOBILE.read_text().replace("    base: planar\n", "    base_locked: true\n")
    assert "needs `base: planar`" in _errors(fixed)["robots[0].base_locked"].message


@needs_erd
def test_continuous_joints_stay_unit_complex_numbers():
    """PR2's forearm and wrist rolls are continuous (cos, sin): named so, at angle 0 initially,
    sampled on the circle."""
    text = _mobile().replace("pybullet_data:franka_panda/panda.urdf",
                             "package://example-robot-data/robots/pr2_description/urdf/pr2.urdf")
    text = text.replace("locked_joints: {panda_finger_joint1: 0.04, panda_finger_joint2: 0.04}", "locked_joints: {}")
    text = text.replace("link: panda_hand", "link: r_gripper_tool_frame").replace(
        "bodies: [panda_hand, panda_leftfinger, panda_rightfinger]", "bodies: []")
    text = text.replace("joints:\n          - {joint: panda_finger_joint1, open: 0.04, closed: 0.0}\n"
                        "          - {joint: panda_finger_joint2, open: 0.04, closed: 0.0}\n", "")
    start = text.index("    robots:\n      panda: {panda_joint1")
    end = text.index("    objects:\n      cube:")
    world = _world(text[:start] + text[end:])
    names = world.robot_joint_names["panda"]  # the robot keeps its name, PR2's URDF
    assert "r_wrist_roll_joint:cos" in names and "r_wrist_roll_joint:sin" in names
    q = world.initial_configuration()
    assert pin.isNormalized(world.model, q)
    index = world.q_names.index("panda/r_wrist_roll_joint:cos")
    assert q[index:index + 2].tolist() == [1.0, 0.0]
    rng = np.random.default_rng(0)
    assert all(pin.isNormalized(world.model, world.random_configuration(rng)) for _ in range(20))


def test_a_mobile_manipulator_drives_its_base_through_plan_check_and_compile(tmp_path):
    from taskc.control import compile_bundle, write_bundle
    from taskc.errors import CompileError
    from taskc.graph import build_graph
    from taskc.plan.artifact import write_plan
    from taskc.plan.check import PlanChecker
    from taskc.plan.planner import plan_world
    from taskc.run.replay import replay_bundle
    from taskc.run.runner import RunError, run_bundle

    world = build_world(MOBILE)
    graph = build_graph(world)
    plan_path = tmp_path / "plan.json"
    outcome = plan_world(world, graph, MOBILE, plan_path, seed=0, max_iterations=2000)
    assert outcome.success
    plan = outcome.plan
    write_plan(plan_path, plan)
    xs = [q[0] for segment in plan.segments for q in segment.q]
    assert max(xs) - min(xs) > 1.0  # the cube goes 2 m: the base drives (the arm reaches < 0.9 m)
    assert all(pin.isNormalized(world.model, np.asarray(q)) for s in plan.segments for q in s.q)
    assert PlanChecker(world, graph, plan).run() == []
    compiled = compile_bundle(plan, graph, world=world)
    bundle_dir = write_bundle(compiled, tmp_path / "bundle")
    from taskc.control.bundle import load_bundle

    bundle = load_bundle(bundle_dir)
    (robot,) = bundle.manifest.robots
    assert robot.joints[:4] == ["root_joint:x", "root_joint:y", "root_joint:cos", "root_joint:sin"]
    assert robot.q_indices[:4] == [0, 1, 2, 3] and not robot.fixed_base
    with pytest.raises(CompileError, match="planar .mobile. base"):
        replay_bundle(bundle, world)
    with pytest.raises(RunError, match="planar .mobile. base"):
        run_bundle(bundle_dir, out_dir=tmp_path / "run")


PR2 = ROOT / "specs" / "hpp_benchmark" / "pr2_two_hand.yaml"
HPP_SHARE = ROOT / "benchmarks" / "hpp_peer" / ".venv-hpp" / "lib" / "python3.11" / "site-packages" / "cmeel.prefix"


@needs_erd
@pytest.mark.skipif(not (HPP_SHARE / "share" / "hpp_tutorial").is_dir(),
                    reason="needs hpp_tutorial's kitchen (benchmarks/hpp_peer/setup_hpp_venv.sh installs it)")
def test_hpps_pr2_two_hand_scene_locks_the_base_in_the_kitchen():
    world = build_world(PR2)
    base = world.planar_bases["pr2"]
    assert base.locked and not world.active_v[base.v_slice].any()
    np.testing.assert_allclose(world.initial_configuration()[base.q_slice], [-3.2, -4.0, 1.0, 0.0])
    # 14 arm joints and the box move; the base, torso, head and laser hang rigidly off the universe, so
    # their pairs with the kitchen are rigid, and the kitchen's far boxes are out of the arms' reach
    assert int(world.active_v.sum()) == 14 + 6
    report = world.pair_report
    assert report["rigid"] > 500 and report["beyond_reach"] > 2000
    assert report["kept"] == len(world.collision_model.collisionPairs) < 1000
    assert pin.isNormalized(world.model, world.initial_configuration())
