"""Long checks, run by ``make bench`` (``pytest -m slow``): many seeds on every example spec.

Every seed must solve within 60 s and its plan must pass the independent checker;
the handover spec must also be deterministic.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from taskc.graph import build_graph
from taskc.plan.artifact import write_plan
from taskc.plan.check import check_plan
from taskc.plan.planner import plan_world
from taskc.world import build_world

ROOT = Path(__file__).resolve().parent.parent
SEEDS = range(10)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["panda_pick_place", "hpp_panda_box", "dual_panda_box_flip"])
def test_every_seed_solves_and_passes_the_checker(name, tmp_path):
    spec = ROOT / "specs" / f"{name}.yaml"
    world = build_world(spec)
    graph = build_graph(world)
    failures = []
    for seed in SEEDS:
        path = tmp_path / f"{seed}.json"
        outcome = plan_world(world, graph, spec, path, seed=seed, timeout_s=60.0)
        if not outcome.success:
            failures.append(f"seed {seed}: no plan")
            continue
        write_plan(path, outcome.plan)
        violations, _ = check_plan(path)
        if violations:
            failures.append(f"seed {seed}: {violations[0].kind}: {violations[0].message}")
    assert not failures, failures


@pytest.mark.slow
def test_handover_plans_are_byte_identical_per_seed(tmp_path):
    spec = ROOT / "specs" / "dual_panda_box_flip.yaml"
    world = build_world(spec)
    graph = build_graph(world)
    for seed in (1, 2):
        first, second = tmp_path / f"{seed}a.json", tmp_path / f"{seed}b.json"
        write_plan(first, plan_world(world, graph, spec, first, seed=seed, timeout_s=60.0).plan)
        other_world = build_world(spec)
        write_plan(second, plan_world(other_world, build_graph(other_world), spec, second, seed=seed,
                                      timeout_s=60.0).plan)
        assert first.read_bytes() == second.read_bytes()
