"""From a spec to a plan file: graph, Manipulation RRT search, then taskc.plan.postprocess."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from taskc.plan.artifact import Plan
from taskc.plan.context import PlanningContext
from taskc.plan.mrrt import ManipulationRRT, PlanResult
from taskc.plan.postprocess import finish_plan


@dataclass
class PlanOutcome:
    success: bool
    plan: Plan | None
    timing: dict
    result: PlanResult
    planner: ManipulationRRT
    metrics: dict


def plan_world(world, graph, spec_path: str | Path, out_path: str | Path, seed: int | None = None,
               timeout_s: float | None = None, progress=None, graph_time_s: float = 0.0,
               start: tuple[np.ndarray, str] | None = None,
               max_iterations: int | None = None) -> PlanOutcome:
    """Plan on ``graph`` of ``world`` from the spec's initial placements, or from ``start``
    (a configuration in the world layout and the name of the graph state it lies in, e.g. the
    configuration estimated during a run), to the spec's goal; the plan records ``start``.
    ``max_iterations`` without ``timeout_s`` bounds the search by iterations only (reproducible
    anywhere); see :class:`~taskc.plan.mrrt.ManipulationRRT`. An object no gripper can grasp at
    its goal (or initial) placement is a ``GraphError`` before the search
    (:mod:`taskc.graph.reachability`)."""
    from taskc.graph.reachability import check_reachability

    check_reachability(graph, None if start is None else start[0], from_spec=start is None)
    planner = ManipulationRRT(world, graph, seed=seed, timeout_s=timeout_s, progress=progress,
                              context=PlanningContext(world), start=start,
                              max_iterations=max_iterations)
    result = planner.solve()
    timing = {"plan_time_s": result.plan_time_s, "graph_time_s": graph_time_s,
              "time_projection_s": result.stats.time_projection_s,
              "time_collision_s": result.stats.time_collision_s}
    if not result.success:
        timing["optimize_time_s"] = 0.0
        return PlanOutcome(False, None, timing, result, planner, {})
    plan, metrics, timing["optimize_time_s"] = finish_plan(world, graph, planner, result.pieces,
                                                         spec_path, out_path)
    return PlanOutcome(True, plan, timing, result, planner, metrics)


def plan_spec(spec_path: str | Path, out_path: str | Path, seed: int | None = None, timeout_s: float | None = None,
              progress=None, max_iterations: int | None = None) -> PlanOutcome:
    from taskc.graph import build_graph
    from taskc.world import build_world

    start = time.perf_counter()
    world = build_world(spec_path)
    graph = build_graph(world)
    graph_time = time.perf_counter() - start
    return plan_world(world, graph, spec_path, out_path, seed, timeout_s, progress, graph_time,
                      max_iterations=max_iterations)


def summary(outcome: PlanOutcome) -> dict:
    """What ``taskc plan --json`` prints."""
    out = {"success": outcome.success, **{k: outcome.timing.get(k) for k in
                                          ("plan_time_s", "graph_time_s", "optimize_time_s")}}
    out["time_projection_s"] = outcome.timing.get("time_projection_s")
    out["time_collision_s"] = outcome.timing.get("time_collision_s")
    stats = outcome.result.stats
    out["iterations"] = stats.iterations
    out["stopped_by"] = outcome.result.stopped_by
    out["max_iterations"] = stats.max_iterations
    out["timeout_s"] = stats.timeout_s
    out["nodes"] = stats.nodes
    out["collision_checks"] = stats.collision_checks
    if outcome.plan is not None:
        out["segments"] = [{"transition": s.transition, "kind": s.kind, "duration_s": s.duration_s}
                           for s in outcome.plan.segments]
        out["metrics"] = outcome.metrics
    else:
        out["segments"] = []
        out["message"] = outcome.result.message
        out["stats"] = stats.to_json()
        out["states_never_reached"] = [s for s in outcome.planner.graph.states if s not in stats.reached_states]
        out["trees"] = outcome.planner.tree_report()
        out["leaves_never_joined"] = outcome.planner.leaves_never_joined()
    return out
