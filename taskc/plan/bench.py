"""``taskc bench``: plan one spec for many seeds, report success rate and time shares."""

from __future__ import annotations

import time

import numpy as np


def quantile(values, q: float) -> float | None:
    return float(np.quantile(np.asarray(values, dtype=float), q)) if len(values) else None


def bench_world(world, graph, seeds: list[int], timeout_s: float | None = None, progress=None) -> dict:
    from taskc.plan.context import PlanningContext
    from taskc.plan.mrrt import ManipulationRRT
    from taskc.plan.postprocess import path_metrics, piece_follower

    runs = []
    context = PlanningContext(world)  # one after the other: the sphere model is built once
    for seed in seeds:
        planner = ManipulationRRT(world, graph, seed=seed, timeout_s=timeout_s, context=context)
        result = planner.solve()
        run = {"seed": seed, "success": result.success, "plan_time_s": result.plan_time_s,
               "iterations": result.stats.iterations, "nodes": result.stats.nodes,
               "collision_checks": result.stats.collision_checks,
               "time_projection_s": result.stats.time_projection_s,
               "time_collision_s": result.stats.time_collision_s}
        if result.success:
            run["n_transitions"] = len(result.pieces)
            run.update({k: v for k, v in path_metrics(world, result.pieces, piece_follower(planner)).items()
                        if k != "object_path_length_m"})
        runs.append(run)
        if progress is not None:
            progress(run)
    return summarize(runs)


def summarize(runs: list[dict]) -> dict:
    ok = [r for r in runs if r["success"]]
    times = [r["plan_time_s"] for r in ok]
    total = sum(r["plan_time_s"] for r in runs) or 1.0
    return {
        "runs": len(runs),
        "success_rate": len(ok) / len(runs) if runs else 0.0,
        "median_time_s": quantile(times, 0.5),
        "p90_time_s": quantile(times, 0.9),
        "median_nodes": quantile([r["nodes"] for r in ok], 0.5),
        "median_collision_checks": quantile([r["collision_checks"] for r in ok], 0.5),
        "share_projection": sum(r["time_projection_s"] for r in runs) / total,
        "share_collision": sum(r["time_collision_s"] for r in runs) / total,
        "median_arm_path_length_rad": quantile([r["arm_path_length_rad"] for r in ok], 0.5),
        "median_tcp_path_length_m": quantile([r["tcp_path_length_m"] for r in ok], 0.5),
        "per_run": runs,
    }


def bench_spec(spec_path, runs: int, first_seed: int = 0, timeout_s: float | None = None, progress=None) -> dict:
    from taskc.graph import build_graph
    from taskc.world import build_world

    start = time.perf_counter()
    world = build_world(spec_path)
    graph = build_graph(world)
    graph_time = time.perf_counter() - start
    out = bench_world(world, graph, list(range(first_seed, first_seed + runs)), timeout_s, progress)
    out["graph_time_s"] = graph_time
    return out
