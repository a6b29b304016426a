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
