"""The checker's shortcuts still catch what coal on every pair at every sample catches.

The checker carries each pair's distance bound along a segment's samples (a pair is bounded
again only where its bodies may have moved by its bound, :mod:`taskc.plan.check_collisions`),
bounds pairs the leaf keeps rigid once unless they are close, and evaluates a constraint
again only where the joints carrying its frames moved (:mod:`taskc.plan.check_leaf`). Each
test builds a path where a shortcut could hide a violation and compares with the brute force.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from taskc.graph import build_graph
from taskc.plan.artifact import Plan
from taskc.plan.check import PlanChecker
from taskc.plan.check_collisions import CollisionSweep, differences
from taskc.plan.check_leaf import LeafSamples
from taskc.plan.context import PlanningContext
from taskc.plan.path import Leaf, grasped_objects
from taskc.plan.planner import plan_world
from taskc.plan.validation import PathValidator, grasp_key
from taskc.world import build_world

SPECS = Path(__file__).resolve().parents[1] / "specs"


@pytest.fixture(scope="module")
def box_world():
    return build_world(SPECS / "hpp_panda_box.yaml")


@pytest.fixture(scope="module")
def pick_place(tmp_path_factory):
    world = build_world(SPECS / "panda_pick_place.yaml")
    graph = build_graph(world)
    out = tmp_path_factory.mktemp("plan") / "plan.json"
    outcome = plan_world(world, graph, SPECS / "panda_pick_place.yaml", out, seed=3, timeout_s=60)
    assert outcome.success, outcome.result.message
    return world, graph, outcome.plan


def _slow_walk(world, rng, q0: np.ndarray, samples: int, step: float) -> np.ndarray:
    """A random walk of the arm joints (``step`` rad per sample and joint at most), objects kept."""
    qs = [q0.copy()]
    arm = world.robot_q["panda"][:7]
    direction = rng.normal(size=len(arm))
    for _ in range(samples - 1):
        direction = 0.8 * direction + 0.2 * rng.normal(size=len(arm))
        q = qs[-1].copy()
        q[arm] = np.clip(q[arm] + step * direction / np.abs(direction).max(),
                         world.model.lowerPositionLimit[arm], world.model.upperPositionLimit[arm])
        qs.append(q)
    return np.array(qs)


def _brute_force(world, qs: np.ndarray) -> dict[int, set[tuple[str, str]]]:
    """Per sample index, the pairs coal finds colliding among every pair of the world."""
    out = {}
    for k, q in enumerate(qs):
        pairs = set(world.colliding_pairs(q))
        if pairs:
            out[k] = pairs
    return out


def _sweep(world, qs: np.ndarray, grasped: dict[str, str]) -> tuple[dict, int]:
    validator = PathValidator(PlanningContext(world), 0.01)
    sweep = CollisionSweep(validator, world.spec.planner.error_threshold)
    validator.use_leaf(grasped)
    dq = differences(world.model, qs)
    result = sweep.run(qs, dq, validator.active_pairs(), grasp_key(grasped))
    names, pairs = world.collision_model.geometryObjects, world.collision_model.collisionPairs
    found = {k: {(names[pairs[p].first].name, names[pairs[p].second].name) for p in hit}
             for k, hit in result.collisions.items()}
    return found, result.pair_bounds


def test_bounds_carried_along_the_samples_find_every_colliding_sample(box_world):
    """Slow random walks into and out of the table and the boxes: the sweep names, at each
    sample, exactly the pairs coal on every pair finds colliding, with far fewer pair bounds."""
    world = box_world
    rng = np.random.default_rng(11)
    colliding_walks, evaluated, brute = 0, 0, 0
    for _ in range(12):
        qs = _slow_walk(world, rng, world.initial_configuration(), 150, 0.04)
        expected = _brute_force(world, qs)
        found, bounds = _sweep(world, qs, {})
        assert found == expected
        colliding_walks += bool(expected)
        evaluated += bounds
        brute += len(qs) * len(world.collision_model.collisionPairs)
    assert colliding_walks >= 3  # the walks do reach collisions (and leave free stretches)
    assert evaluated < 0.5 * brute  # the bounds were carried: most pairs skipped most samples


def test_a_grasped_object_carried_into_an_obstacle_is_found(pick_place):
    """The cube in the hand (pairs with the hand rigid on the leaf, others active): a walk that
    drives it into the table is caught at the samples where coal catches it."""
    world, graph, _ = pick_place
    rng = np.random.default_rng(4)
    gripper = world.grippers["panda/gripper"]
    data = world.model.createData()
    cube = world.objects["cube"].q_slice
    q0 = world.initial_configuration()
    pin.framesForwardKinematics(world.model, data, q0)
    in_hand = pin.SE3.Identity()
    hits = 0
    for _ in range(8):
        qs = _slow_walk(world, rng, q0, 100, 0.03)
        for q in qs:  # the cube follows the gripper frame
            pin.framesForwardKinematics(world.model, data, q)
            q[cube] = pin.SE3ToXYZQUAT(data.oMf[gripper.frame_id] * in_hand)
        expected = _brute_force(world, qs)
        found, _ = _sweep(world, qs, {"cube": "panda/gripper"})
        assert found == expected
        hits += any(("cube" in a or "cube" in b) for pairs in expected.values() for a, b in pairs)
    assert hits  # the carried cube did hit something


def test_a_pair_far_at_first_then_driven_into_the_table_fails_check(pick_place):
    """Samples that approach the table slowly: far at the start (the pair's bound covers many
    samples), colliding at the end. Every sample coal finds colliding is reported."""
    world, graph, plan = pick_place
    document = json.loads(plan.model_dump_json())
    segment = document["segments"][0]
    n = len(segment["q"])
    start = np.array(segment["q"][0])
    dive = start.copy()
    dive[:7] = [0.0, 1.2, 0.0, -1.0, 0.0, 1.5, 0.8]  # arm leaning forward: the hand in the table
    qs = [pin.interpolate(world.model, start, dive, k / (n - 1)) for k in range(n)]
    segment["q"] = [q.tolist() for q in qs]
    expected = [k for k, q in enumerate(qs) if not world.is_collision_free(q)]
    assert expected and expected[0] > n // 4
    checker = PlanChecker(world, graph, Plan.model_validate(document), max_violations=10**6)
    violations = checker.run()
    at_samples = sorted(v.t for v in violations
                        if v.kind == "collision" and v.segment == 0 and "between" not in v.message)
    assert at_samples == [segment["times"][k] for k in expected]


def test_a_placed_object_sunk_into_its_support_is_a_collision_and_a_drift(pick_place):
    """The cube rests on the table (a pair the leaf keeps rigid, close: bounded at every
    sample): sunk 1 cm at one sample, it is reported there as moved and in collision."""
    world, graph, plan = pick_place
    document = json.loads(plan.model_dump_json())
    segment = document["segments"][0]
    k = len(segment["q"]) // 2
    z = world.objects["cube"].q_slice.start + 2
    segment["q"][k][z] -= 0.01
    violations = PlanChecker(world, graph, Plan.model_validate(document)).run()
    t = segment["times"][k]
    at_k = {v.kind for v in violations if v.segment == 0 and v.t == pytest.approx(t)}
    assert {"leaf", "collision"} <= at_k
    collision = next(v for v in violations if v.kind == "collision")
    assert "cube" in collision.message and "table" in collision.message


def test_the_checker_s_leaf_test_equals_the_planner_s_on_every_sample(pick_place):
    """:class:`LeafSamples` (constraint errors reused where the joints carrying their frames
    did not move) gives the residual and drifts of :class:`Leaf` on every stored sample, and
    still sees a constraint break when a placed object moves."""
    world, graph, plan = pick_place
    context = PlanningContext(world)
    threshold = world.spec.planner.error_threshold
    for segment in plan.segments:
        transition = graph.transitions[segment.transition]
        grasped = grasped_objects(world, graph.states[transition.containing_state])
        constraints = transition.constraints_with_rhs(transition.leaf_of(segment.q[0]))
        leaf = Leaf(context, transition, segment.q[0], grasped, threshold, constraints=constraints)
        samples = LeafSamples(world, context.data, constraints, segment.q[0], grasped)
        for q in segment.q:
            residual, drifts = samples.evaluate(q)
            assert residual == pytest.approx(leaf.residual(q), abs=1e-15)
            assert drifts == pytest.approx(leaf.drifts(q), abs=1e-12)
        moved = segment.q[-1].copy()
        moved[world.objects["cube"].q_slice.start] += 0.003
        residual, drifts = samples.evaluate(moved)
        assert drifts["cube"] > 0.002
        assert residual == pytest.approx(leaf.residual(moved), abs=1e-15)


def test_subset_and_coarse_sphere_bounds_agree_with_the_planner_s(box_world):
    """The checker's two cheaper entry points to the sphere model: ``lower_bounds_of`` gives the
    planner's ``lower_bounds`` on any subset of pairs, ``coarse_lower_bounds`` (one sphere per
    geometry) never exceeds it, and both stay below coal's distance of pairs apart."""
    world = box_world
    spheres = PlanningContext(world).sphere_bounds
    rng = np.random.default_rng(2)
    q0 = world.initial_configuration()
    for _ in range(30):
        q = world.random_configuration(rng)
        for info in world.objects.values():
            q[info.q_slice] = q0[info.q_slice]
        full = spheres.lower_bounds(q)
        subset = rng.permutation(spheres.n_pairs)[: int(rng.integers(1, spheres.n_pairs))]
        np.testing.assert_allclose(spheres.lower_bounds_of(q, subset), full[subset], atol=1e-12)
        coarse = spheres.coarse_lower_bounds(q, np.arange(spheres.n_pairs))
        finite = np.isfinite(full)
        assert np.all(coarse[finite] <= full[finite] + 1e-12)
        assert np.all(np.isinf(coarse[~finite]))


# ------------------------------------------------------------------------------ the kitchen

KITCHEN = SPECS / "kitchen" / "panda_kitchen.yaml"


def test_the_committed_kitchen_is_what_its_generator_writes(tmp_path):
    """``specs/kitchen/`` is generated by ``benchmarks/kitchen_scene.py``: re-running it gives the
    same bytes (spec, URDF, meshes)."""
    import subprocess
    import sys

    script = Path(__file__).resolve().parents[1] / "benchmarks" / "kitchen_scene.py"
    subprocess.run([sys.executable, str(script), "--out", str(tmp_path)], check=True,
                   capture_output=True)
    for path in sorted(KITCHEN.parent.rglob("*")):
        if path.is_file():
            assert (tmp_path / path.relative_to(KITCHEN.parent)).read_bytes() == path.read_bytes(), path


@pytest.mark.slow
def test_the_kitchen_plans_checks_clean_and_a_shelf_hit_fails(tmp_path):
    """About 5,000 mesh pairs: the planner solves, the plan checks clean; the same plan with one
    sample's arm raised into the shelves fails check on a kitchen item."""
    world = build_world(KITCHEN)
    graph = build_graph(world)
    assert len(world.collision_model.collisionPairs) > 4500
    outcome = plan_world(world, graph, KITCHEN, tmp_path / "plan.json", seed=0, timeout_s=120)
    assert outcome.success, outcome.result.message
    assert PlanChecker(world, graph, outcome.plan).run() == []
    document = json.loads(outcome.plan.model_dump_json())
    segment = document["segments"][0]
    k = len(segment["q"]) // 2
    q = np.array(segment["q"][k])
    q[:7] = [0.0, 0.5, 0.0, -1.0, 0.0, 1.5, 0.8]  # the arm leaning into the rack over the counter
    hits = [p for p in world.colliding_pairs(q) if "kitchen" in p[0] or "kitchen" in p[1]]
    assert hits
    segment["q"][k] = q.tolist()
    violations = PlanChecker(world, graph, Plan.model_validate(document)).run()
    collisions = [v for v in violations if v.kind == "collision" and "between" not in v.message]
    assert collisions and "env/kitchen" in collisions[0].message
