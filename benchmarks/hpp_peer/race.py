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

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

SPEC = ROOT / "specs" / "hpp_panda_box.yaml"


def run_taskc(seeds: list[int]) -> list[dict]:
    from taskc.graph import build_graph
    from taskc.plan.mrrt import ManipulationRRT
    from taskc.plan.planner import path_metrics, piece_follower
    from taskc.world import build_world

    world = build_world(SPEC)
    graph = build_graph(world)
    out = []
    for seed in seeds:
        planner = ManipulationRRT(world, graph, seed=seed)
        result = planner.solve()
        row = {"seed": seed, "success": result.success, "plan_time_s": result.plan_time_s,
               "collision_checks": result.stats.collision_checks,
               "time_collision_s": result.stats.time_collision_s,
               "time_projection_s": result.stats.time_projection_s}
        if result.success:
            metrics = path_metrics(world, result.pieces, piece_follower(planner))
            row.update(arm_path_length_rad=metrics["arm_path_length_rad"], tcp_path_length_m=metrics["tcp_path_length_m"],
                       box_path_length_m=next(iter(metrics["object_path_length_m"].values()), 0.0),
                       n_transitions=len(result.pieces))
        out.append(row)
    return out


def _q(values, q):
    import numpy as np

    return float(np.quantile(values, q)) if values else float("nan")


def summary(rows: list[dict]) -> dict:
    ok = [r for r in rows if r.get("success")]
    t = [r["plan_time_s"] for r in ok]
    return {"runs": len(rows), "success_rate": len(ok) / max(len(rows), 1), "median_time_s": _q(t, 0.5),
            "p90_time_s": _q(t, 0.9),
            "median_arm_path_length_rad": _q([r["arm_path_length_rad"] for r in ok], 0.5),
            "median_tcp_path_length_m": _q([r["tcp_path_length_m"] for r in ok], 0.5)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--quick", action="store_true", help="10 seeds")
    parser.add_argument("--no-hpp", action="store_true", help="taskc only")
    parser.add_argument("--json", type=Path, help="write both result lists here")
    args = parser.parse_args()
    seeds = list(range(10 if args.quick else args.seeds))
    taskc_rows = run_taskc(seeds)
    hpp_rows = []
    if not args.no_hpp:
        from benchmarks.hpp_peer.run_hpp import run_hpp

        hpp_rows = run_hpp(seeds)
    a, b = summary(taskc_rows), summary(hpp_rows) if hpp_rows else None
    print(f"{'':28s}{'taskc':>12s}{'HPP':>12s}")
    for key in ("runs", "success_rate", "median_time_s", "p90_time_s", "median_arm_path_length_rad",
                "median_tcp_path_length_m"):
        print(f"{key:28s}{a[key]:12.4g}{(b[key] if b else float('nan')):12.4g}")
    if b and b["median_time_s"] == b["median_time_s"]:
        print(f"median plan time ratio taskc / HPP: {a['median_time_s'] / b['median_time_s']:.2f}")
    if hpp_rows:
        print(f"HPP lift cuts: {sum(1 for r in hpp_rows if r.get('lift_cut'))}/{len(hpp_rows)}")
    if args.json:
        args.json.write_text(json.dumps({"taskc": taskc_rows, "hpp": hpp_rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
