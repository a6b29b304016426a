"""Trajectory quality of the example plans: executed duration against rest to rest, the extra
compute, and the independent check of the timed path, per spec and seed.

    python benchmarks/trajectory_bench.py [--seeds 10 | --seed-list N ...] [--specs NAME ...] [--timeout 120]
                                          [--json OUT]

Per plan: ``duration_s`` (chains of pieces without a required stop timed as one trajectory),
``rest_to_rest_duration_s`` (every piece rest to rest, same limits), the reduction, chains timed
and left rest to rest, the lower bound on the duration of any trajectory through the same junctions
with the same stops and limits (:mod:`taskc.plan.duration_bound`) and the reduction it allows, arm /
TCP / object path lengths, the junctions re-chosen on their contact neighbour's branch
(:mod:`taskc.plan.junctions`), ``optimize_time_s`` (detours, junctions, shortcut, straightening,
timing), ``chain_timing_time_s`` (the timing across pieces alone: the extra
compute over rest-to-rest timing; toppra's first import, about 1.5 s, is paid before the first
plan) and whether ``taskc check`` passes on the stored timed samples.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
from pathlib import Path

from taskc.graph import build_graph
from taskc.plan.check import PlanChecker
from taskc.plan.duration_bound import duration_lower_bound
from taskc.plan.planner import plan_world
from taskc.plan.timing import joint_limits
from taskc.world import build_world

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ("panda_pick_place", "hpp_panda_box", "dual_panda_box_flip", "talos_box_flip")


def measure(name: str, seeds, timeout_s: float) -> list[dict]:
    import toppra  # noqa: F401  (its import, ~1.5 s, is not a plan's compute)

    spec = ROOT / "specs" / f"{name}.yaml"
    world = build_world(spec)
    graph = build_graph(world)
    out = Path(tempfile.gettempdir()) / "trajectory_bench.json"
    rows = []
    vmax, amax = joint_limits(world)
    for seed in seeds:
        outcome = plan_world(world, graph, spec, out, seed=seed, timeout_s=timeout_s)
        if not outcome.success:
            rows.append({"spec": name, "seed": seed, "success": False})
            continue
        m = outcome.metrics
        violations = PlanChecker(world, graph, outcome.plan).run()
        bound = duration_lower_bound(world.model, outcome.plan.segments, vmax, amax)
        rows.append({"spec": name, "seed": seed, "success": True, "duration_s": m["duration_s"],
                     "rest_to_rest_duration_s": m["rest_to_rest_duration_s"],
                     "reduction": 1.0 - m["duration_s"] / m["rest_to_rest_duration_s"],
                     "lower_bound_s": bound, "bound_reduction": 1.0 - bound / m["rest_to_rest_duration_s"],
                     "chains": m["chains"], "chains_rest_to_rest": m["chains_rest_to_rest"],
                     # absent from the metrics of code before the junction pass (a bench of an older snapshot)
                     "junctions_rechosen": m.get("junctions_rechosen", 0),
                     "segments": len(outcome.plan.segments),
                     "samples": sum(len(segment.times) for segment in outcome.plan.segments),
                     "arm_path_length_rad": m["arm_path_length_rad"],
                     "tcp_path_length_m": m["tcp_path_length_m"], "objects_m": m["object_path_length_m"],
                     "optimize_time_s": outcome.timing["optimize_time_s"],
                     "chain_timing_time_s": m["chain_timing_time_s"], "check_ok": not violations,
                     "check": [v.format() for v in violations[:2]]})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="seeds 0 to N-1")
    parser.add_argument("--seed-list", type=int, nargs="+", help="these seeds instead of --seeds")
    parser.add_argument("--specs", nargs="*", default=list(EXAMPLES))
    parser.add_argument("--json", type=Path)
    parser.add_argument("--timeout", type=float, default=120.0, help="search wall clock per plan (s)")
    args = parser.parse_args()
    report = {}
    for name in args.specs:
        rows = measure(name, args.seed_list or range(args.seeds), args.timeout)
        report[name] = rows
        ok = [r for r in rows if r["success"]]
        print(f"\n{name}: {len(ok)}/{len(rows)} planned, {sum(r['check_ok'] for r in ok)} pass taskc check")
        print("seed  segments  samples  duration s  rest-to-rest s  reduction  bound s (reduction)  chains (r2r)"
              "  optimize ms  chain timing ms  junctions moved")
        for r in ok:
            print(f"{r['seed']:4d}  {r['segments']:8d}  {r['samples']:7d}  {r['duration_s']:10.3f}"
                  f"  {r['rest_to_rest_duration_s']:14.3f}"
                  f"  {100 * r['reduction']:8.1f}%  {r['lower_bound_s']:7.3f} ({100 * r['bound_reduction']:5.1f}%)"
                  f"  {r['chains']:10d} ({r['chains_rest_to_rest']})"
                  f"  {1e3 * r['optimize_time_s']:11.0f}  {1e3 * r['chain_timing_time_s']:15.0f}"
                  f"  {r['junctions_rechosen']:15d}")
        if ok:
            print(f"median reduction {100 * statistics.median(r['reduction'] for r in ok):.1f}% "
                  f"(min {100 * min(r['reduction'] for r in ok):.1f}%; the bound allows at most "
                  f"{100 * statistics.median(r['bound_reduction'] for r in ok):.1f}% median, "
                  f"{100 * max(r['bound_reduction'] for r in ok):.1f}% max), median duration "
                  f"{statistics.median(r['duration_s'] for r in ok):.3f} s vs "
                  f"{statistics.median(r['rest_to_rest_duration_s'] for r in ok):.3f} s rest to rest; "
                  f"median extra compute {1e3 * statistics.median(r['chain_timing_time_s'] for r in ok):.0f} ms,"
                  f" optimize {1e3 * statistics.median(r['optimize_time_s'] for r in ok):.0f} ms")
    if args.json:
        args.json.write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
