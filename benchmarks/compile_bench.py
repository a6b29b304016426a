"""Compile-time benchmark of `compile_bundle` on every example spec (budget: 1 s each).

    .venv/bin/python benchmarks/compile_bench.py [--repeat 5] [--replay] [--json]

Each spec is planned once (seed 0, taskc.plan), then compiled ``--repeat`` times with
its world and graph already built (what `compile_bundle` costs); ``--replay`` also
replays the bundle open loop in PlaCo and reports the worst error per frame.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="one compile per spec instead of --repeat")
    parser.add_argument("--replay", action="store_true")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("specs", nargs="*", help="spec files (default: specs/*.yaml)")
    args = parser.parse_args()

    from taskc.control import compile_bundle, load_bundle, write_bundle
    from taskc.graph import build_graph
    from taskc.plan.planner import plan_spec
    from taskc.run.replay import replay_bundle
    from taskc.world import build_world

    specs = [Path(s) for s in args.specs] or sorted((ROOT / "specs").glob("*.yaml"))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for spec in specs:
            started = time.perf_counter()
            outcome = plan_spec(spec, Path(tmp) / f"{spec.stem}.plan.json", seed=0)
            plan_time = time.perf_counter() - started
            if not outcome.success:
                rows.append({"spec": spec.stem, "error": "no plan"})
                continue
            world = build_world(spec)
            graph = build_graph(world)  # the planner's graph: compile_bundle checks the plan's graph hash
            times = []
            for _ in range(1 if args.quick else args.repeat):
                bundle = compile_bundle(outcome.plan, graph, world=world)
                times.append(bundle.compile_time_s)
            started = time.perf_counter()
            directory = write_bundle(bundle, Path(tmp) / f"{spec.stem}.bundle")
            write_time = time.perf_counter() - started
            row = {"spec": spec.stem, "segments": len(bundle.segments),
                   "duration_s": round(bundle.manifest.duration_s, 3), "plan_time_s": round(plan_time, 3),
                   "compile_first_s": round(times[0], 4), "compile_median_s": round(statistics.median(times), 4),
                   "compile_max_s": round(max(times), 4), "write_s": round(write_time, 4),
                   "visual_servoing_segments": sum(s.visual_servoing.used for s in bundle.segments),
                   "within_budget": max(times) <= 1.0}
            if args.replay:
                report = replay_bundle(load_bundle(directory), world)
                row["replay_max_error_mm"] = {k: round(v * 1e3, 4) for k, v in report.position_error.items()}
                row["replay_time_s"] = round(report.time_s, 3)
            rows.append(row)
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    for row in rows:
        print(json.dumps(row))


if __name__ == "__main__":
    main()
