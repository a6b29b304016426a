"""taskc vs HPP on the reference scene or a scene of HPP's suite, side by side in one run.

Usage (repo root): ``.venv/bin/python benchmarks/hpp_peer/race.py [--scene NAME|all] [--seeds 50]
[--quick] [--no-hpp] [--json [FILE]]``.
``--scene panda_box`` (the default) races on ``specs/hpp_panda_box.yaml`` against ``run_hpp.py``;
a scene of HPP's benchmark suite (``suite.SCENES``: ``specs/hpp_benchmark/<name>.yaml`` against
``hpp_suite.py``) or ``all`` (every scene, one after the other) races there. taskc's search
time is ``plan_time_s``, what HPP's ``solve()`` measures. Prints one table per scene with
success rates, medians, p90, path lengths (arm, box, TCP: ``median_*_path_length_*`` on each
side) and the time ratio, and per path length the number of seeds on which taskc's is longer
than HPP's; ``--json`` prints ``{"scene", "taskc", "hpp", "ratio", "longer_than_hpp"}`` per
scene (a list for ``all``), ``--json FILE`` writes that plus every seed's row to FILE. The
planners alternate seed by seed (taskc seed i, then HPP seed i), and ``--json FILE`` is rewritten
after every seed, so a stopped run keeps the seeds it finished.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

SPEC = ROOT / "specs" / "hpp_panda_box.yaml"


def run_taskc(seeds: list[int], check: bool = False, spec: Path = SPEC) -> list[dict]:
    """plan + shortcut + timing per seed (what ``taskc plan`` does); lengths after the shortcut.

    ``check``: also run the independent plan checker (``taskc check``) on every plan (outside the
    plan time; its setup and run are ``check_time_s``).
    """
    solve = taskc_solver(spec, check)
    return [solve(seed) for seed in seeds]


def taskc_solver(spec: Path = SPEC, check: bool = False):
    """Build the world and graph of ``spec`` once; return ``seed -> row`` (one plan per call)."""
    import tempfile

    from taskc.graph import build_graph
    from taskc.world import build_world

    world = build_world(spec)
    graph = build_graph(world)
    out_path = Path(tempfile.gettempdir()) / f"race_plan_{spec.stem}.json"
    return lambda seed: _taskc_row(world, graph, spec, out_path, seed, check)


def _taskc_row(world, graph, spec: Path, out_path: Path, seed: int, check: bool) -> dict:
    """One seed of taskc: its row (see ``run_taskc``)."""
    from taskc.plan.planner import plan_world

    rise = 2 * world.spec.planner.preplacement_distance
    outcome = plan_world(world, graph, spec, out_path, seed=seed)
    result = outcome.result
    row = {"seed": seed, "success": result.success, "plan_time_s": result.plan_time_s,
           "optimize_time_s": outcome.timing.get("optimize_time_s"),
           "collision_checks": result.stats.collision_checks,
           "time_collision_s": result.stats.time_collision_s,
           "time_projection_s": result.stats.time_projection_s}
    if result.success:
        metrics = outcome.plan.metrics
        kinds = [s.kind for s in outcome.plan.segments]
        box = next(iter(metrics.object_path_length_m.values()), 0.0)
        cycles = kinds.count("grasp")
        # the box must rise and come down by the preplacement distance and travel A -> B at least
        pose = {name: world.object_pose(outcome.plan.segments[0].q[0], name) for name in world.objects}
        goal = world.goal_object_poses()
        straight = sum(float(np.linalg.norm((goal[n].translation - pose[n].translation)[:2])) for n in goal)
        row.update(arm_path_length_rad=metrics.arm_path_length_rad,
                   raw_arm_path_length_rad=metrics.raw_arm_path_length_rad,
                   tcp_path_length_m=metrics.tcp_path_length_m, box_path_length_m=box,
                   n_transitions=len(kinds), n_grasp_cycles=cycles, useless_regrasp=cycles > 1,
                   lift_cut=box < cycles * rise + straight - 1e-4,
                   trajectory_duration_s=metrics.duration_s)
        if check:
            from taskc.plan.check import PlanChecker

            start = time.perf_counter()
            violations = PlanChecker(world, graph, outcome.plan).run()
            row["check_time_s"] = time.perf_counter() - start  # its setup and run, as check_bench.py
            row["check_ok"] = not violations
            row["check_violations"] = [v.format() for v in violations[:3]]
    return row


def _q(values, q):
    return float(np.quantile(values, q)) if values else float("nan")


def _median(rows: list[dict], key: str) -> float:
    """Median of ``key`` over the rows that have it (NaN when none does: HPP's suite rows have no box length)."""
    return _q([r[key] for r in rows if r.get(key) is not None], 0.5)


def summary(rows: list[dict]) -> dict:
    ok = [r for r in rows if r.get("success")]
    t = [r["plan_time_s"] for r in ok]
    return {"runs": len(rows), "success_rate": len(ok) / max(len(rows), 1), "median_time_s": _q(t, 0.5),
            "p90_time_s": _q(t, 0.9),
            "median_optimize_time_s": _median(ok, "optimize_time_s"),
            "median_arm_path_length_rad": _median(ok, "arm_path_length_rad"),
            "median_tcp_path_length_m": _median(ok, "tcp_path_length_m"),
            "median_box_path_length_m": _median(ok, "box_path_length_m"),
            "lift_cuts": sum(1 for r in ok if r.get("lift_cut")),
            "useless_regrasps": sum(1 for r in ok if r.get("useless_regrasp")),
            "median_check_over_search": _q([r["check_time_s"] / r["plan_time_s"] for r in ok
                                            if r.get("check_time_s") is not None], 0.5),
            "max_check_over_search": max((r["check_time_s"] / r["plan_time_s"] for r in ok
                                          if r.get("check_time_s") is not None), default=float("nan"))}


def scene_names(choice: str) -> list[str]:
    """The scenes ``--scene`` names: ``panda_box``, one of HPP's suite, or ``all`` of them."""
    from benchmarks.hpp_peer.suite import SCENES

    names = ["panda_box", *SCENES]
    if choice == "all":
        return names
    if choice not in names:
        raise SystemExit(f"unknown scene {choice!r}; scenes: {', '.join(names)}, all")
    return [choice]


def race(scene: str, seeds: list[int], check: bool, with_hpp: bool, on_row=None) -> tuple[dict, dict]:
    """Both planners on one scene: (summary ``{"scene", "taskc", "hpp", "ratio"}``, every row).

    The two planners alternate seed by seed (taskc seed i, then HPP seed i), so that a change of
    the machine's load hits both sides alike. ``on_row(result, rows)`` is called after every seed
    with the summary and rows so far (``--json FILE`` rewrites FILE there: a stopped run keeps them).
    """
    from benchmarks.hpp_peer.suite import SCENES, run_hpp_suite

    spec = SPEC if scene == "panda_box" else SCENES[scene]
    solve = taskc_solver(spec, check)
    taskc_rows, hpp_rows = [], []
    for seed in seeds:
        taskc_rows.append(solve(seed))
        if with_hpp and scene == "panda_box":
            from benchmarks.hpp_peer.run_hpp import run_hpp

            hpp_rows.extend(run_hpp([seed]))
        elif with_hpp:
            hpp_rows.extend(run_hpp_suite(scene, [seed]))
        if on_row is not None:
            on_row(*race_summary(scene, taskc_rows, hpp_rows))
    return race_summary(scene, taskc_rows, hpp_rows)


def race_summary(scene: str, taskc_rows: list[dict], hpp_rows: list[dict]) -> tuple[dict, dict]:
    """(summary ``{"scene", "taskc", "hpp", "ratio", "longer_than_hpp"}``, rows) of the seeds so far."""
    a, b = summary(taskc_rows), summary(hpp_rows) if hpp_rows else None
    ratio = a["median_time_s"] / b["median_time_s"] if b and b["median_time_s"] == b["median_time_s"] else None
    return ({"scene": scene, "taskc": a, "hpp": b, "ratio": ratio,
             "longer_than_hpp": longer_than_hpp(taskc_rows, hpp_rows) if hpp_rows else None},
            {"scene": scene, "taskc": taskc_rows, "hpp": hpp_rows})


PATH_KEYS = ("arm_path_length_rad", "box_path_length_m", "tcp_path_length_m")


def longer_than_hpp(taskc_rows: list[dict], hpp_rows: list[dict]) -> dict:
    """Per path length, on how many seeds both solved taskc's path is longer than HPP's (same seed)."""
    hpp = {r["seed"]: r for r in hpp_rows if r.get("success")}
    both = [(r, hpp[r["seed"]]) for r in taskc_rows if r.get("success") and r["seed"] in hpp]
    out = {"seeds_compared": len(both)}
    for key in PATH_KEYS:
        pairs = [(t[key], h[key]) for t, h in both if t.get(key) is not None and h.get(key) is not None]
        out[key] = sum(1 for t, h in pairs if t > h)
    return out


ROWS = ("runs", "success_rate", "median_time_s", "p90_time_s", "median_optimize_time_s",
        "median_arm_path_length_rad", "median_tcp_path_length_m", "median_box_path_length_m", "lift_cuts",
        "useless_regrasps")


def print_table(result: dict, taskc_rows: list[dict], check: bool) -> None:
    a, b = result["taskc"], result["hpp"]
    print(f"scene {result['scene']}")
    print(f"{'':28s}{'taskc':>12s}{'HPP':>12s}")
    for key in ROWS:
        print(f"{key:28s}{a.get(key, float('nan')):12.4g}{(b.get(key, float('nan')) if b else float('nan')):12.4g}")
    if result["ratio"] is not None:
        print(f"median plan time ratio taskc / HPP: {result['ratio']:.2f}")
        if b["p90_time_s"] == b["p90_time_s"] and b["p90_time_s"] > 0:
            print(f"p90 plan time ratio taskc / HPP: {a['p90_time_s'] / b['p90_time_s']:.2f}")
    longer = result.get("longer_than_hpp")
    if longer:
        print(f"seeds where taskc's path is longer than HPP's (of {longer['seeds_compared']}): "
              + ", ".join(f"{key} {longer[key]}" for key in PATH_KEYS))
    if check:
        checked = [r for r in taskc_rows if r.get("success")]
        print(f"taskc check: {sum(1 for r in checked if r.get('check_ok'))}/{len(checked)} plans pass, "
              f"check / search median {a['median_check_over_search']:.3g}, max {a['max_check_over_search']:.3g}")


def _finite(value):
    """``value`` with every NaN (a median over no solved run) as None, so the output is strict JSON."""
    if isinstance(value, float) and value != value:
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="panda_box", help="panda_box (default), a scene of HPP's suite, or all")
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--quick", action="store_true", help="10 seeds")
    parser.add_argument("--no-hpp", action="store_true", help="taskc only")
    parser.add_argument("--json", nargs="?", const="-", default=None, metavar="FILE",
                        help="print the summaries as JSON (FILE: write them and every row there)")
    parser.add_argument("--check", action="store_true",
                        help="run taskc's plan checker on every plan (outside the plan time)")
    args = parser.parse_args()
    seeds = list(range(10 if args.quick else args.seeds))
    results, rows = [], []

    def write(partial: list[dict], partial_rows: list[dict]) -> None:
        if args.json and args.json != "-":
            payload = _finite(partial[0] if len(partial) == 1 else partial)
            Path(args.json).write_text(json.dumps({"summary": payload, "rows": _finite(partial_rows)}, indent=1))

    for scene in scene_names(args.scene):
        result, scene_rows = race(scene, seeds, args.check, not args.no_hpp,
                                  on_row=lambda r, sr: write([*results, r], [*rows, sr]))
        results.append(result)
        rows.append(scene_rows)
        if args.json != "-":
            print_table(result, scene_rows["taskc"], args.check)
    if args.json == "-":
        print(json.dumps(_finite(results[0] if len(results) == 1 else results), indent=1))
    write(results, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
