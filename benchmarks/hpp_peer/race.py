"""taskc vs HPP on the reference scene, side by side in one run (issue 4).

Usage (repo root): ``.venv/bin/python benchmarks/hpp_peer/race.py [--seeds 50] [--quick] [--no-hpp]``.
taskc plans ``specs/hpp_panda_box.yaml`` for each seed (search time = ``plan_time_s``,
what HPP's ``solve()`` measures); HPP runs in its own venv through ``run_hpp.py``.
Prints one table with medians, p90, success rates, path lengths and the time ratio.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

SPEC = ROOT / "specs" / "hpp_panda_box.yaml"


def run_taskc(seeds: list[int], check: bool = False) -> list[dict]:
    """plan + shortcut + timing per seed (what ``taskc plan`` does); lengths after the shortcut.

    ``check``: also run the independent plan checker (``taskc check``) on every plan (untimed).
    """
    import tempfile

    from taskc.graph import build_graph
    from taskc.plan.planner import plan_world
    from taskc.world import build_world

    world = build_world(SPEC)
    graph = build_graph(world)
    out_path = Path(tempfile.gettempdir()) / "race_plan.json"
    rise = 2 * world.spec.planner.preplacement_distance
    out = []
    for seed in seeds:
        outcome = plan_world(world, graph, SPEC, out_path, seed=seed)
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

                violations = PlanChecker(world, graph, outcome.plan).run()
                row["check_ok"] = not violations
                row["check_violations"] = [v.format() for v in violations[:3]]
        out.append(row)
    return out


def _q(values, q):
    return float(np.quantile(values, q)) if values else float("nan")


def summary(rows: list[dict]) -> dict:
    ok = [r for r in rows if r.get("success")]
    t = [r["plan_time_s"] for r in ok]
    return {"runs": len(rows), "success_rate": len(ok) / max(len(rows), 1), "median_time_s": _q(t, 0.5),
            "p90_time_s": _q(t, 0.9),
            "median_optimize_time_s": _q([r["optimize_time_s"] for r in ok], 0.5),
            "median_arm_path_length_rad": _q([r["arm_path_length_rad"] for r in ok], 0.5),
            "median_tcp_path_length_m": _q([r["tcp_path_length_m"] for r in ok], 0.5),
            "median_box_path_length_m": _q([r["box_path_length_m"] for r in ok], 0.5),
            "lift_cuts": sum(1 for r in ok if r.get("lift_cut")),
            "useless_regrasps": sum(1 for r in ok if r.get("useless_regrasp"))}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--quick", action="store_true", help="10 seeds")
    parser.add_argument("--no-hpp", action="store_true", help="taskc only")
    parser.add_argument("--json", type=Path, help="write both result lists here")
    parser.add_argument("--check", action="store_true", help="run taskc's plan checker on every plan (untimed)")
    args = parser.parse_args()
    seeds = list(range(10 if args.quick else args.seeds))
    taskc_rows = run_taskc(seeds, check=args.check)
    hpp_rows = []
    if not args.no_hpp:
        from benchmarks.hpp_peer.run_hpp import run_hpp

        hpp_rows = run_hpp(seeds)
    a, b = summary(taskc_rows), summary(hpp_rows) if hpp_rows else None
    print(f"{'':28s}{'taskc':>12s}{'HPP':>12s}")
    for key in ("runs", "success_rate", "median_time_s", "p90_time_s", "median_optimize_time_s",
                "median_arm_path_length_rad", "median_tcp_path_length_m", "median_box_path_length_m", "lift_cuts",
                "useless_regrasps"):
        print(f"{key:28s}{a[key]:12.4g}{(b[key] if b else float('nan')):12.4g}")
    if b and b["median_time_s"] == b["median_time_s"]:
        print(f"median plan time ratio taskc / HPP: {a['median_time_s'] / b['median_time_s']:.2f}")
    if b and b["median_time_s"] == b["median_time_s"]:
        print(f"p90 plan time ratio taskc / HPP: {a['p90_time_s'] / b['p90_time_s']:.2f}")
    if args.check:
        checked = [r for r in taskc_rows if r.get("success")]
        print(f"taskc check: {sum(1 for r in checked if r.get('check_ok'))}/{len(checked)} plans pass")
    if args.json:
        args.json.write_text(json.dumps({"taskc": taskc_rows, "hpp": hpp_rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
