"""Planner, checker and compiler agree: every plan the planner returns passes `check` and `compile`.

They share one definition of each tolerance and geometric test (:mod:`taskc.graph.tolerances`).
First the two defects of issue 11, reproduced: a cube centred on the table polygon's edge (the
planner's placement accepted it within its 1e-4 tolerance, the compiler's inside test refused
it), and a checker message whose rounding hid the excess (``error 0.0001 > 0.0001``). Then the
property: plans of the examples and of generated pick-and-place scenes (the cube anywhere on
the table, near its edges included, with random handle subsets) all pass both.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from taskc.control.compiler import compile_bundle, placement_of
from taskc.graph import build_graph
from taskc.graph.tolerances import PolygonEdges, contact_radius, exceeds
from taskc.plan.check import PlanChecker
from taskc.plan.planner import plan_spec
from taskc.plan.trajectory import must_stop
from taskc.world import build_world

SPECS = Path(__file__).resolve().parent.parent / "specs"
PICK_PLACE = SPECS / "panda_pick_place.yaml"
EDGE_X = 0.2  # the pick-and-place table polygon's near edge (world x)
HALF = 0.025  # the cube's half size: its bottom polygon's radius is HALF * sqrt(2)


@pytest.fixture(scope="module")
def pick_place():
    world = build_world(PICK_PLACE)
    return world, build_graph(world)


def _cube_at(world, x: float, y: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    q = world.initial_configuration()
    rotation = pin.utils.rpyToMatrix(0.0, 0.0, yaw)
    world.set_object_pose(q, "cube", pin.SE3(rotation, np.array([x, y, HALF + 1e-4])))
    return q


def test_a_cube_centred_on_the_polygon_edge_is_no_placement_for_any_stage(pick_place):
    """Issue 11 (a): centre at x = 0.19995, edge at 0.2: half the cube overhangs the table."""
    world, graph = pick_place
    q = _cube_at(world, EDGE_X - 5e-5)
    placement = graph.constraints["place_cube"]
    assert not placement.satisfied(q, graph.threshold)  # the planner neither makes nor accepts it
    assert placement_of(world, q, "cube") is None  # the compiler agrees it is no placement
    radius = contact_radius(world.surfaces["cube/bottom"].vertices_2d)
    assert radius == pytest.approx(HALF * np.sqrt(2))
    assert placement.value(q)[3] == pytest.approx(radius + 5e-5, abs=1e-9)  # the excess row


@pytest.mark.parametrize("yaw", [0.0, 0.4, np.pi / 4])
def test_every_placement_the_planner_accepts_the_compiler_recognises(pick_place, yaw):
    """Across the margin's boundary: constraint satisfied (planner, checker) => compiler's placement."""
    world, graph = pick_place
    placement = graph.constraints["place_cube"]
    radius = HALF * np.sqrt(2)
    accepted = 0
    for x in EDGE_X + radius + np.linspace(-2e-4, 2e-4, 41):
        q = _cube_at(world, float(x), 0.1, yaw)
        if placement.satisfied(q, graph.threshold):
            accepted += 1
            found = placement_of(world, q, "cube")
            assert found is not None and found[:2] == ("cube/bottom", "env/table_top"), (x, found)
        # the whole bottom polygon lies on the table wherever the planner may put the centre
        inside = PolygonEdges(world.surfaces["env/table_top"].vertices_2d)
        if placement.satisfied(q, graph.threshold):
            corners = [world.object_pose(q, "cube").act(np.array([sx * HALF, sy * HALF, -HALF]))
                       for sx in (-1, 1) for sy in (-1, 1)]
            table = world.frame_pose(q, world.surfaces["env/table_top"].frame_id)
            for corner in corners:
                assert inside.excess(table.actInv(corner)[:2])[0] < graph.threshold
    assert 0 < accepted < 41  # the sweep crosses the boundary


def test_a_checker_message_shows_the_excess():
    """Issue 11 (b): ``error 0.0001 > 0.0001`` hid by rounding an error just over the threshold."""
    assert exceeds(1.17e-4, 1e-4) == "0.000117 > 0.0001"
    assert exceeds(1.00004e-4, 1e-4) == "0.000100004 > 0.0001"
    assert exceeds(1e-4, 1e-4) == "0.0001 >= 0.0001"


@pytest.fixture(scope="module")
def pick_place_plan(tmp_path_factory):
    out = tmp_path_factory.mktemp("agree") / "plan.json"
    outcome = plan_spec(PICK_PLACE, out, seed=0)
    assert outcome.success
    return outcome.plan


def test_the_checker_refuses_a_sample_just_over_the_threshold_and_says_by_how_much(pick_place,
                                                                                   pick_place_plan):
    """A stored sample whose residual is 1.00004e-4 is refused, and the message shows it."""
    world, graph = pick_place
    plan = pick_place_plan.model_copy(deep=True)
    segment = plan.segments[0]  # free motion: the cube rests on the table
    placement = graph.constraints["place_cube"]
    z = world.objects["cube"].q_slice.start + 2
    k = len(segment.q) // 2
    q = segment.q[k]
    q[z] += 1.00004e-4 - placement.value(q)[0]  # the height row, the others are ~0
    checker = PlanChecker(world, graph, plan)
    violations = [v for v in checker.run() if v.kind == "constraint"]
    assert violations, "the perturbed sample was accepted"
    printed = re.search(r"error (\S+) > (\S+)\)", violations[0].message)
    assert printed is not None, violations[0].message
    assert float(printed.group(1)) > float(printed.group(2))


def test_inradius_is_the_largest_margin_a_polygon_can_take():
    rectangle = PolygonEdges(np.array([[0.2, -0.6], [0.8, -0.6], [0.8, 0.6], [0.2, 0.6]]))
    assert rectangle.inradius() == pytest.approx(0.3)
    triangle = PolygonEdges(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]))
    assert triangle.inradius() == pytest.approx((2 - np.sqrt(2)) / 2)  # the incircle's radius
    centre = np.array([0.5, 0.0])
    assert rectangle.excess(centre, 0.3 - 1e-9)[0] == 0.0 < rectangle.excess(centre, 0.3 + 1e-6)[0]


# ------------------------------------------------------------------------------ checker collisions


@pytest.mark.parametrize("example", ["panda_pick_place", "hpp_panda_box", "dual_panda_box_flip"])
def test_the_broad_phase_gives_coal_s_answer_on_every_pair(example):
    """The checker's sample test (sphere bounds, then coal) equals coal on every pair."""
    from taskc.plan.context import PlanningContext
    from taskc.plan.validation import PathValidator

    world = build_world(SPECS / f"{example}.yaml")
    validator = PathValidator(PlanningContext(world), 0.01)
    every = np.arange(len(world.collision_model.collisionPairs))
    rng = np.random.default_rng(5)
    q0 = world.initial_configuration()
    answers = []
    for _ in range(300):
        q = world.random_configuration(rng)
        for info in world.objects.values():
            q[info.q_slice] = q0[info.q_slice]
        free = validator.pair_lower_bounds(q, every) is not None
        assert free == world.is_collision_free(q)
        answers.append(free)
    assert any(answers) and not all(answers)  # both answers were exercised


def _crossing(world, rng) -> tuple[np.ndarray, np.ndarray]:
    """Two collision-free configurations whose straight interpolation goes deep into a collision."""
    q0 = world.initial_configuration()
    for _ in range(20000):
        qa = world.random_configuration(rng)
        qa[world.objects["cube"].q_slice] = q0[world.objects["cube"].q_slice]
        qb = qa.copy()
        qb[:7] += rng.normal(scale=0.4, size=7)
        if not (world.within_limits(qb) and world.is_collision_free(qa) and world.is_collision_free(qb)):
            continue
        if not any(world.is_collision_free(pin.interpolate(world.model, qa, qb, s)) for s in (0.4, 0.5, 0.6)):
            return qa, qb
    raise AssertionError("no crossing pair found")


def test_the_checker_finds_a_collision_between_two_free_samples(pick_place, pick_place_plan):
    """Bounds certify pairs between samples; the pair that collides is not certified, and found."""
    world, graph = pick_place
    qa, qb = _crossing(world, np.random.default_rng(3))
    plan = pick_place_plan.model_copy(deep=True)
    segment = plan.segments[0]  # free motion: the cube stays where qa and qb keep it
    k = len(segment.q) // 2
    segment.q[k], segment.q[k + 1] = qa, qb
    violations = PlanChecker(world, graph, plan).run()
    between = [v for v in violations if v.kind == "collision" and "between samples" in v.message]
    assert between and between[0].t == pytest.approx(segment.times[k])
    assert not [v for v in violations if v.kind == "collision" and "between" not in v.message]


# ------------------------------------------------------------------------------ the property


def _scene(tmp: Path, rng: np.random.Generator, index: int) -> Path:
    """The pick-and-place with the cube at random start and goal (near the edges included),
    a random yaw and a random non-empty subset of its two handles."""
    text = PICK_PLACE.read_text()
    margin = HALF * np.sqrt(2)

    def position() -> tuple[float, float]:
        near_edge = rng.random() < 0.5  # within 5 mm of the band's edge the margin leaves
        x = EDGE_X + margin + rng.uniform(0.0, 0.005) if near_edge else rng.uniform(0.3, 0.6)
        return x, rng.uniform(-0.3, 0.3)

    (xi, yi), (xg, yg) = position(), position()
    while np.hypot(xi - xg, yi - yg) < 0.1:
        xg, yg = position()
    text = text.replace("cube: {pose: {position: [0.45, -0.15, 0.025]}}",
                        f"cube: {{pose: {{position: [{xi:.4f}, {yi:.4f}, 0.025], "
                        f"rpy: [0, 0, {rng.uniform(-1, 1):.3f}]}}}}")
    text = text.replace("cube: {pose: {position: [0.45, 0.15, 0.025]}}",
                        f"cube: {{pose: {{position: [{xg:.4f}, {yg:.4f}, 0.025]}}}}")
    keep = rng.integers(3)  # 0: top_x only, 1: top_y only, 2: both
    blocks = {"top_x": "      - name: top_x\n", "top_y": "      - name: top_y\n"}
    drop = {0: "top_y", 1: "top_x"}.get(int(keep))
    if drop is not None:
        start = text.index(blocks[drop])
        end = text.index("approach_axis: [0, 0, 1]\n", start) + len("approach_axis: [0, 0, 1]\n")
        text = text[:start] + text[end:]
    path = tmp / f"scene_{index}.yaml"
    path.write_text(text)
    return path


def _assert_timed_across_pieces(plan, where: str) -> None:
    """The checked samples are the timed path: no slower than rest to rest, at rest exactly
    where a gripper acts or a contact changes, the same velocity on both sides of a junction."""
    metrics = plan.metrics
    assert metrics.duration_s <= metrics.rest_to_rest_duration_s + 1e-9, where
    for before, after in zip(plan.segments[:-1], plan.segments[1:], strict=True):
        np.testing.assert_array_equal(before.v[-1], after.v[0], err_msg=where)
        if must_stop(before.kind, after.kind):
            assert not np.any(before.v[-1]), f"{where}: moving between {before.kind} and {after.kind}"


def _assert_agree(spec: Path, seeds, out: Path, timeout_s: float) -> int:
    """Plan ``spec`` at ``seeds``; every returned plan must check clean and compile. Returns how many."""
    world = build_world(spec)
    graph = build_graph(world)
    planned = 0
    for seed in seeds:
        outcome = plan_spec(spec, out / f"{spec.stem}_{seed}.json", seed=seed, timeout_s=timeout_s)
        if not outcome.success:
            continue
        planned += 1
        violations = PlanChecker(world, graph, outcome.plan).run()
        assert not violations, f"{spec.name} seed {seed}: " + "; ".join(v.format() for v in violations)
        _assert_timed_across_pieces(outcome.plan, f"{spec.name} seed {seed}")
        compile_bundle(outcome.plan, graph, world=world)  # raises CompileError on disagreement
    return planned


@pytest.mark.parametrize("example", ["panda_pick_place", "hpp_panda_box", "dual_panda_box_flip"])
def test_every_example_plan_checks_and_compiles(example, tmp_path):
    seeds = [1, 2] if example == "dual_panda_box_flip" else [1, 2, 3]
    assert _assert_agree(SPECS / f"{example}.yaml", seeds, tmp_path, 60.0) == len(seeds)


def test_every_generated_scene_plan_checks_and_compiles(tmp_path):
    rng = np.random.default_rng(11)
    planned = sum(_assert_agree(_scene(tmp_path, rng, i), [i], tmp_path, 20.0) for i in range(6))
    assert planned >= 4  # the property is about returned plans; most scenes must give one


@pytest.mark.slow
def test_many_seeds_and_scenes_check_and_compile(tmp_path):
    for example in ("panda_pick_place", "hpp_panda_box", "dual_panda_box_flip"):
        _assert_agree(SPECS / f"{example}.yaml", range(10), tmp_path, 60.0)
    rng = np.random.default_rng(1100)
    planned = sum(_assert_agree(_scene(tmp_path, rng, i), [i, i + 100], tmp_path, 30.0) for i in range(40))
    assert planned >= 60
