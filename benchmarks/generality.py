"""Issue 11's failure classes (specs/generality/): seeds solved, median / p90 search time, and
whether every plan passes `taskc check` and `taskc compile`; the two refused specs: the error and
how long it took to say so.

    .venv/bin/python benchmarks/generality.py [--seeds 20] [--timeout 60] [--specs swap,masked]
        [--no-verify] [--json OUT]

Plans the world and graph once per spec (one PlanningContext, runs one after the other), as
`taskc bench` does; each returned plan is assembled (shortcut, timing), checked with the
independent checker and compiled. Prints one line per spec.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SOLVABLE = ("swap", "masked", "flip")
REFUSED = ("unreachable", "forbidden")


def solve_spec(name: str, seeds: int, timeout_s: float, verify: bool) -> dict:
    from taskc.control.compiler import compile_bundle
    from taskc.graph import build_graph
    from taskc.plan.check import PlanChecker
    from taskc.plan.context import PlanningContext
    from taskc.plan.mrrt import ManipulationRRT
    from taskc.plan.postprocess import finish_plan
    from taskc.world import build_world

    spec = ROOT / "specs" / "generality" / f"{name}.yaml"
    world = build_world(spec)
    graph = build_graph(world)
    context = PlanningContext(world)
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(seeds):
            planner = ManipulationRRT(world, graph, seed=seed, timeout_s=timeout_s, context=context)
            result = planner.solve()
            run = {"seed": seed, "success": result.success, "time_s": result.plan_time_s,
                   "iterations": result.stats.iterations, "nodes": result.stats.nodes}
            if result.success:
                plan, metrics, _ = finish_plan(world, graph, planner, result.pieces, spec,
                                               Path(tmp) / f"{seed}.json")
                run["segments"] = len(plan.segments)
                run["object_path_m"] = sum(metrics["object_path_length_m"].values())
                if verify:
                    violations = PlanChecker(world, graph, plan).run()
                    run["check"] = not violations
                    try:
                        compile_bundle(plan, graph, world=world)
                        run["compile"] = True
                    except Exception as error:  # noqa: BLE001 - reported, not hidden
                        run["compile"] = False
                        run["compile_error"] = str(error)[:200]
            runs.append(run)
            print(f"  {name} seed {seed}: {'ok' if run['success'] else 'FAILED'} {run['time_s']:.2f} s"
                  + (f", {run['segments']} segments, check {run.get('check')}, compile "
                     f"{run.get('compile')}" if run["success"] else ""), file=sys.stderr, flush=True)
    ok = [r for r in runs if r["success"]]
    times = [r["time_s"] for r in ok]
    return {"spec": name, "runs": len(runs), "solved": len(ok),
            "median_time_s": float(np.median(times)) if times else None,
            "p90_time_s": float(np.quantile(times, 0.9)) if times else None,
            "median_segments": float(np.median([r["segments"] for r in ok])) if ok else None,
            "checked": sum(bool(r.get("check")) for r in ok),
            "compiled": sum(bool(r.get("compile")) for r in ok), "per_run": runs}


def refuse_spec(name: str) -> dict:
    """`validate`, `graph` and `plan` on a spec that must be refused: message and seconds each."""
    import subprocess

    spec = ROOT / "specs" / "generality" / f"{name}.yaml"
    taskc = [sys.executable, "-m", "taskc"]
    out = {"spec": name}
    with tempfile.TemporaryDirectory() as tmp:
        for stage, args in (("validate", ["validate", str(spec)]),
                            ("graph", ["graph", str(spec), "-o", tmp, "--image", "none"]),
                            ("plan", ["plan", str(spec), "-o", f"{tmp}/p.json", "--timeout", "60"])):
            start = time.perf_counter()
            done = subprocess.run(taskc + args, capture_output=True, text=True, cwd=ROOT)
            text = (done.stdout + done.stderr).strip().splitlines()
            error = next((line for line in text if "error" in line.lower()), text[-1] if text else "")
            out[stage] = {"exit": done.returncode, "seconds": round(time.perf_counter() - start, 2),
                          "message": error[:300]}
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--timeout", type=float, default=60.0)
    parser.add_argument("--specs", default=",".join(SOLVABLE + REFUSED))
    parser.add_argument("--no-verify", action="store_true", help="skip check and compile")
    parser.add_argument("--json", type=Path, help="write the figures to this file")
    args = parser.parse_args(argv)
    results = []
    for name in args.specs.split(","):
        if name in REFUSED:
            r = refuse_spec(name)
            results.append(r)
            for stage in ("validate", "graph", "plan"):
                s = r[stage]
                print(f"{name:12s} {stage:8s} exit {s['exit']} in {s['seconds']:.1f} s: {s['message']}")
            continue
        r = solve_spec(name, args.seeds, args.timeout, not args.no_verify)
        results.append(r)
        med = "-" if r["median_time_s"] is None else f"{r['median_time_s']:.2f}"
        p90 = "-" if r["p90_time_s"] is None else f"{r['p90_time_s']:.2f}"
        print(f"{name:12s} solved {r['solved']}/{r['runs']} within {args.timeout:g} s, median {med} s, "
              f"p90 {p90} s, median segments {r['median_segments']}, check {r['checked']}/{r['solved']}, "
              f"compile {r['compiled']}/{r['solved']}", flush=True)
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
