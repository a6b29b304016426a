"""A legged robot (TALOS, floating base): its world, its balance constraints, the refusals.

Real models: TALOS from example-robot-data (``talos_data``), Pinocchio and coal.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from ruamel.yaml import YAML
from test_constraints import finite_differences

from taskc.errors import GraphError
from taskc.graph.balance import ComInSupport, balance_violations, support_polygon
from taskc.world.feet import convex_hull

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "specs" / "talos_box_flip.yaml"


@pytest.fixture(scope="module")
def world():
    from taskc.world import build_world

    return build_world(SPEC)


@pytest.fixture(scope="module")
def graph(world):
    from taskc.graph import build_graph

    return build_graph(world, prune=False)


def _near_stance(world, rng, spread=0.3):
    """The initial configuration with every moving joint and the base perturbed by up to ``spread``."""
    q = world.initial_configuration()
    v = rng.uniform(-spread, spread, world.nv) * world.active_v
    return pin.integrate(world.model, q, v)


def test_floating_base_is_a_free_flyer_root_at_base_pose(world):
    base = world.bases["talos"]
    assert world.model.names[base.joint_id] == "talos/root_joint"
    assert (base.q_slice.stop - base.q_slice.start, base.v_slice.stop - base.v_slice.start) == (7, 6)
    q = world.initial_configuration()
    np.testing.assert_allclose(q[base.q_slice], [0, 0, 1.01927, 0, 0, 0, 1])
    assert world.q_names[base.q_slice.start + 6] == "talos/root_joint:qw"
    assert world.active_v[base.v_slice].all()
    # the soles of the half-sitting posture are on the ground
    for foot in world.feet.values():
        assert abs(world.frame_pose(q, foot.frame_id).translation[2]) < 1e-5
        np.testing.assert_allclose(np.abs(foot.polygon), [[0.105, 0.065]] * 4)  # the foot box's bottom face


def test_random_configurations_keep_unit_quaternions_within_the_base_bounds(world):
    rng = np.random.default_rng(0)
    base = world.bases["talos"]
    for _ in range(200):
        q = world.random_configuration(rng)
        quaternion = q[base.q_slice][3:]
        assert abs(np.linalg.norm(quaternion) - 1.0) < 1e-12
        assert world.within_limits(q)
        tilt = pin.log3(base.initial.rotation.T @ pin.Quaternion(quaternion[3], *quaternion[:3]).matrix())
        assert np.all(np.abs(tilt) <= 0.5 + 1e-9)
        clamped = world.clamp(q * np.r_[1, 1, 1, 2, 2, 2, 2, np.ones(world.nq - 7)])
        assert abs(np.linalg.norm(clamped[base.q_slice][3:]) - 1.0) < 1e-12


def test_floating_base_collision_pairs_include_the_table_and_the_legs(world):
    names = world.collision_model.geometryObjects
    pairs = {(names[p.first].name, names[p.second].name) for p in world.collision_model.collisionPairs}
    assert any("base_link" in a and "table" in b for a, b in pairs)
    assert ("talos/leg_left_3_link_0", "talos/leg_right_3_link_0") in pairs
    assert world.pair_report["srdf"] > 0


def test_every_state_and_transition_carries_the_balance_constraints(graph):
    balance = {"talos/left_sole_link on the ground", "talos/right_sole_link on the ground",
               "talos/com in support"}
    for state in graph.states.values():
        assert balance <= {c.name for c in state.constraints}, state.name
    for transition in graph.transitions.values():
        assert balance <= {c.name for c in transition.path_constraints}, transition.name


def test_balance_jacobians_match_finite_differences(world, graph):
    rng = np.random.default_rng(3)
    constraints = [c for c in graph.constraints.values() if c.kind in ("foot", "balance")]
    com = next(c for c in constraints if isinstance(c, ComInSupport))
    outside = 0
    for _ in range(12):
        q = _near_stance(world, rng)
        outside += com.value(q)[0] > 0
        for constraint in constraints:
            numeric = finite_differences(constraint, world.model, q)
            scale = max(1.0, np.abs(numeric).max())
            assert np.abs(constraint.jacobian(q) - numeric).max() / scale < 1e-6, constraint.name
    assert 0 < outside < 12  # both branches of the excess row (inside and outside) were exercised


def test_com_in_support_has_its_meaning(world, graph):
    com = graph.constraints["talos/com in support"]
    q = world.initial_configuration()
    assert com.value(q)[0] == 0.0 and balance_violations(graph, q) == []
    centre = pin.centerOfMass(world.model, world.model.createData(), q)  # robot and box
    assert abs(com.com(com._updated(q))[2] - centre[2]) < 0.01  # the box is 0.2 kg of 90 kg
    # lean the whole robot forward about the ankles by moving the base: the CoM leaves the polygon
    leaning = q.copy()
    leaning[0] += 0.3
    assert com.value(leaning)[0] > 0.1 and com.outside(leaning) > 0.05
    assert "outside the support polygon" in balance_violations(graph, leaning)[0]
    polygon = support_polygon(world, list(world.feet.values()), q)
    assert len(polygon) == 4 and np.ptp(polygon[:, 1]) == pytest.approx(0.17 + 0.13, abs=1e-3)


def test_projection_onto_a_state_keeps_the_feet_and_balances(world, graph):
    from taskc.graph import Projector

    projector = Projector(world, threshold=1e-4)
    rng = np.random.default_rng(5)
    state = graph.states["talos/left_gripper grasps box/top_x"]
    feet = [world.frame_pose(world.initial_configuration(), f.frame_id) for f in world.feet.values()]
    successes = 0
    for _ in range(5):
        result = projector.project(world.random_configuration(rng), state.constraints, rng=rng, restarts=10)
        if not result.success:
            continue
        successes += 1
        for foot, before in zip(world.feet.values(), feet, strict=True):
            moved = pin.log6(before.actInv(world.frame_pose(result.q, foot.frame_id))).vector
            assert np.linalg.norm(moved) < 1e-4
        assert balance_violations(graph, result.q) == []
    assert successes >= 4


def test_convex_hull_is_counter_clockwise_without_inner_points():
    hull = convex_hull(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.5, 0]]))
    assert len(hull) == 4
    x, y = hull[:, 0], hull[:, 1]
    assert 0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) == pytest.approx(1.0)


def _variant(tmp_path, edit) -> Path:
    yaml = YAML()
    data = yaml.load(SPEC.read_text())
    edit(data)
    path = tmp_path / "talos_variant.yaml"
    with open(path, "w") as stream:
        yaml.dump(data, stream)
    return path


def test_feet_off_the_ground_are_refused_with_the_spec_line(tmp_path):
    from taskc.graph import build_graph
    from taskc.world import build_world

    def lift(data):
        data["robots"][0]["base_pose"]["position"][2] = 1.07

    path = _variant(tmp_path, lift)
    with pytest.raises(GraphError) as error:
        build_graph(build_world(path), prune=False)
    line = next(i for i, text in enumerate(path.read_text().splitlines(), 1) if "left_sole_link" in text)
    message = str(error.value)
    assert f"talos_variant.yaml:{line}:" in message and "robots[0].feet[0]" in message
    assert "+0.0507 m from the ground" in message and "stepping is out of scope" in message


# --------------------------------------------------------------------------- balance: sliding (HPP's pyrene)

PYRENE = ROOT / "specs" / "hpp_benchmark" / "pyrene_on_the_ground.yaml"
SLIDING = ["pyrene/left_sole_link on the ground", "pyrene/right_sole_link relative to left_sole_link",
           "pyrene/com relative to left_sole_link"]


@pytest.fixture(scope="module")
def pyrene():
    from taskc.graph import build_graph
    from taskc.world import build_world

    world = build_world(PYRENE)
    return world, build_graph(world, prune=False)


def test_sliding_balance_is_the_feet_relative_pose_the_reference_foot_height_and_the_com(pyrene):
    world, graph = pyrene
    assert list(graph.states) == ["free"] and graph.transitions["Loop | f"].weight == 1.0  # robot-only task
    state = graph.states["free"]
    assert [c.name for c in state.constraints if c.kind in ("foot", "balance")] == SLIDING
    assert [graph.constraints[name].dim for name in SLIDING] == [3, 6, 3]
    assert "pyrene/com in support" not in graph.constraints
    q_init = world.initial_configuration()
    assert state.residual(q_init) < 1e-9  # the spec's start: HPP's q1 projected on q0's right-hand sides


def test_sliding_jacobians_match_finite_differences(pyrene):
    world, graph = pyrene
    rng = np.random.default_rng(7)
    for _ in range(6):
        q = _near_stance(world, rng)
        for name in SLIDING:
            constraint = graph.constraints[name]
            numeric = finite_differences(constraint, world.model, q)
            scale = max(1.0, np.abs(numeric).max())
            assert np.abs(constraint.jacobian(q) - numeric).max() / scale < 1e-6, name


def test_sliding_feet_slide_together_with_the_com_over_them(pyrene):
    from taskc.graph import Projector

    world, graph = pyrene
    state = graph.states["free"]
    q_init = world.initial_configuration()
    left, right = (world.feet[f"pyrene/{s}_sole_link"].frame_id for s in ("left", "right"))
    com = graph.constraints[SLIDING[2]]
    start_left = world.frame_pose(q_init, left)
    # move and turn the base: the projection slides both feet along, flat on the ground
    q = q_init.copy()
    q[:2] += [0.4, -0.3]
    q = pin.integrate(world.model, q, np.r_[np.zeros(5), 0.4, np.zeros(world.nv - 6)])
    result = Projector(world, threshold=1e-6).project(q, state.constraints)
    assert result.success
    moved_left = world.frame_pose(result.q, left)
    assert np.linalg.norm(moved_left.translation[:2] - start_left.translation[:2]) > 0.3
    assert abs(moved_left.translation[2]) < 1e-5 and abs(moved_left.rotation[2, 2] - 1) < 1e-9
    relative = world.frame_pose(q_init, left).actInv(world.frame_pose(q_init, right))
    after = moved_left.actInv(world.frame_pose(result.q, right))
    assert np.linalg.norm(pin.log6(relative.actInv(after)).vector) < 1e-5
    np.testing.assert_allclose(com.in_foot(com._updated(result.q)), com.target, atol=1e-5)
    assert balance_violations(graph, result.q) == []
    # swing the legs back under a still upper body: the CoM leaves the polygon of the feet where they are
    leaning = q_init.copy()
    for side in ("left", "right"):
        leaning[world.joint_q_index("pyrene", f"leg_{side}_3_joint")] += 0.6
    assert "outside the support polygon" in balance_violations(graph, leaning)[0]


def _pyrene_variant(tmp_path, edit) -> Path:
    yaml = YAML()
    data = yaml.load(PYRENE.read_text())
    edit(data)
    path = tmp_path / "pyrene_variant.yaml"
    with open(path, "w") as stream:
        yaml.dump(data, stream)
    return path


def _line_of(path: Path, key: str, after: str) -> int:
    lines = path.read_text().splitlines()
    start = next(i for i, text in enumerate(lines) if text.strip().startswith(after))
    return next(i for i, text in enumerate(lines[start:], start + 1) if text.strip().startswith(key))


def test_a_goal_whose_feet_moved_apart_is_refused_as_a_step(tmp_path):
    from taskc.graph import build_graph
    from taskc.world import build_world

    def spread(data):  # the right hip opens 0.3 rad at the goal: the right foot leaves its place
        data["task"]["goal"]["robots"]["pyrene"]["leg_right_2_joint"] = -0.3

    path = _pyrene_variant(tmp_path, spread)
    with pytest.raises(GraphError) as error:
        build_graph(build_world(path), prune=False)
    message = str(error.value)
    assert f"pyrene_variant.yaml:{_line_of(path, 'pyrene:', 'goal:')}:" in message
    assert "task.goal.robots.pyrene" in message and "foot `right_sole_link`" in message
    assert "where it stands relative to `left_sole_link`" in message and "walking is out of scope" in message


def test_a_fixed_balance_goal_elsewhere_on_the_ground_is_refused_as_a_step(tmp_path):
    from taskc.graph import build_graph
    from taskc.world import build_world

    def fixed(data):  # the same task with the feet fixed: the goal stands 0.7 m from the start
        data["robots"][0]["balance"] = "fixed"

    path = _pyrene_variant(tmp_path, fixed)
    with pytest.raises(GraphError) as error:
        build_graph(build_world(path), prune=False)
    message = str(error.value)
    assert f"pyrene_variant.yaml:{_line_of(path, 'pyrene:', 'base_poses:')}:" in message
    assert "task.goal.base_poses.pyrene" in message and "foot `left_sole_link`" in message
    assert "where it stands at the initial configuration" in message and "`balance: fixed`" in message


def test_balance_keys_need_a_floating_base(tmp_path):
    from taskc.errors import SpecError
    from taskc.spec.loader import load_spec

    def bolted(data):
        robot = data["robots"][0]
        robot["base"] = "fixed"
        del robot["feet"]

    with pytest.raises(SpecError) as error:
        load_spec(_pyrene_variant(tmp_path, bolted))
    messages = {i.path: i.message for i in error.value.issues if i.severity == "error"}
    assert "has no floating base" in messages["task.goal.base_poses.pyrene"]
    assert "needs `base: floating`" in messages["robots[0].balance"]
    assert "a fixed base has none" in messages["robots[0].base_bounds"]


def test_a_goal_placement_only_a_step_reaches_is_refused_before_the_search(tmp_path):
    from taskc.graph import build_graph
    from taskc.graph.reachability import check_reachability
    from taskc.world import build_world

    def far(data):  # a 2 m table; the box's goal 1.1 m in front of the feet
        data["environment"]["contact_surfaces"][0]["polygon"] = [[0.3, -0.4, 0.75], [2.3, -0.4, 0.75],
                                                                 [2.3, 0.4, 0.75], [0.3, 0.4, 0.75]]
        data["environment"]["obstacles"][0]["shape"]["size"] = [2.0, 0.8, 0.05]
        data["environment"]["obstacles"][0]["pose"]["position"] = [1.3, 0, 0.725]
        data["task"]["goal"]["objects"]["box"]["pose"]["position"] = [1.1, -0.12, 0.81]

    path = _variant(tmp_path, far)
    graph = build_graph(build_world(path), prune=False)
    with pytest.raises(GraphError) as error:
        check_reachability(graph)
    message = str(error.value)
    assert "task.goal.objects.box" in message and "cannot be grasped at its goal placement" in message
    assert "reaching further needs a step" in message
