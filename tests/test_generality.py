"""Issue 11's failure classes as specs (specs/generality/): the three that have a plan are solved,
every plan checks and compiles; the two that have none are refused with the object, the rule and
the spec line. benchmarks/generality.py measures them over 20 seeds."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from taskc.cli import app
from taskc.control.compiler import compile_bundle
from taskc.errors import SpecError
from taskc.graph import build_graph
from taskc.plan.check import PlanChecker
from taskc.plan.planner import plan_world
from taskc.world import build_world

GENERALITY = Path(__file__).resolve().parents[1] / "specs" / "generality"


@pytest.mark.parametrize(("name", "seed"), [("swap", 0), ("masked", 1), ("flip", 0)])
def test_each_failure_class_is_planned_checked_and_compiled(name, seed, tmp_path):
    spec = GENERALITY / f"{name}.yaml"
    world = build_world(spec)
    graph = build_graph(world)
    outcome = plan_world(world, graph, spec, tmp_path / "plan.json", seed=seed, max_iterations=3000)
    assert outcome.success, outcome.result.message
    assert not PlanChecker(world, graph, outcome.plan).run()
    compile_bundle(outcome.plan, graph, world=world)
    if name == "swap":  # three pick-and-places: one cube waits on a buffer placement
        assert sum(s.kind == "grasp" for s in outcome.plan.segments) >= 3
    if name == "flip":  # a regrasp on a side face between two placements
        assert sum(s.kind == "grasp" for s in outcome.plan.segments) >= 2


def test_an_iteration_budget_gives_the_same_swap_plan(tmp_path):
    spec = GENERALITY / "swap.yaml"
    world = build_world(spec)
    graph = build_graph(world)
    plans = [plan_world(world, graph, spec, tmp_path / f"{i}.json", seed=4, max_iterations=3000).plan
             for i in range(2)]
    assert plans[0].content_sha256() == plans[1].content_sha256()


def test_the_all_forbidding_rule_set_is_refused_by_validate_and_graph():
    spec = GENERALITY / "forbidden.yaml"
    result = CliRunner().invoke(app, ["validate", str(spec)])
    assert result.exit_code == 1
    assert "no gripper may grasp handle `cube/top`" in result.output and "grasp_rules[0]" in result.output
    with pytest.raises(SpecError, match="no gripper may grasp handle `cube/top`"):
        build_graph(build_world(spec))  # what `graph` and `plan` run: the same error, before any search


def test_the_goal_two_metres_away_is_refused_by_validate():
    result = CliRunner().invoke(app, ["validate", str(GENERALITY / "unreachable.yaml")])
    assert result.exit_code == 1
    assert "object `cube` at [2, 0, 0.025] (goal pose) is out of reach" in result.output
    with pytest.raises(SpecError, match="out of reach"):
        build_world(GENERALITY / "unreachable.yaml")  # `graph` and `plan` load the spec the same way


def test_a_search_that_stops_early_names_the_leaves_never_joined(tmp_path):
    from taskc.plan.planner import plan_spec, summary

    outcome = plan_spec(GENERALITY / "swap.yaml", tmp_path / "p.json", seed=0, max_iterations=2)
    assert not outcome.success
    apart = {a["state"]: a["leaves_per_tree"] for a in summary(outcome)["leaves_never_joined"]}
    assert set(apart["free"]) == {"0", "1"}  # both trees are in `free`, the cubes elsewhere in each
