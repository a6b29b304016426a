"""The local executor's speedup: the same campaign with one worker, then with two, wall times and ratio.

    python benchmarks/campaign_speedup.py [SPEC] [--trials K] [--vision oracle] [--out DIR] [--json]

Runs ``taskc campaign SPEC --trials K --vision V --seed S --workers 1 -o DIR/workers-1``, then
the same with ``--workers 2`` into ``DIR/workers-2`` (both directories emptied first, so
every trial plans, compiles and runs in both: nothing is resumed), each as its own process,
one after the other, and prints the two wall times and their ratio ``speedup = T1 / T2``
(the issue's target: >= 1.8 on two cores). Also printed: the median trial time of each
campaign (``results.jsonl``'s ``timing``: how much two workers slow each other's trials)
and the load average before and after each run (other jobs on the machine share the cores:
a ratio measured under load says how much of the two cores the campaign got, not what the
executor can do).

The two campaigns are the same draws (same spec, seed and ranges), so their ``summary.json``
success rates must agree; this script checks it and says so. A timing, not a test: it
asserts nothing about the ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SPEC = ROOT / "specs" / "panda_pick_place.yaml"


def run_campaign(spec: Path, trials: int, vision: str, seed: int, workers: int, directory: Path) -> dict:
    """One campaign in a fresh ``directory``: its wall time, median trial time and load averages."""
    shutil.rmtree(directory, ignore_errors=True)
    command = [sys.executable, "-m", "taskc", "campaign", str(spec), "--trials", str(trials),
               "--vision", vision, "--seed", str(seed), "--workers", str(workers), "-o", str(directory)]
    load_before = os.getloadavg()[0]
    start = time.perf_counter()
    completed = subprocess.run(command, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if completed.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({completed.returncode}):\n{completed.stderr[-2000:]}")
    lines = [json.loads(line) for line in (directory / "results.jsonl").read_text().splitlines() if line]
    trial_times = [line["timing"]["total_s"] for line in lines if "total_s" in line.get("timing", {})]
    summary = json.loads((directory / "summary.json").read_text())
    return {
        "workers": workers,
        "command": " ".join(command),
        "wall_s": round(wall, 2),
        "trials": len(lines),
        "median_trial_s": round(statistics.median(trial_times), 2) if trial_times else None,
        "load_before": round(load_before, 2),
        "load_after": round(os.getloadavg()[0], 2),
        "vs_success_rate": summary["vs"]["success_rate"],
        "no_vs_success_rate": summary["no_vs"]["success_rate"],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("spec", nargs="?", type=Path, default=DEFAULT_SPEC)
    parser.add_argument("--trials", type=int, default=20, help="trials per campaign (default 20)")
    parser.add_argument("--vision", default="oracle", choices=["oracle", "render"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("campaign_speedup"),
                        help="directory of the two campaigns (default ./campaign_speedup)")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args(argv)
    runs = [run_campaign(args.spec.resolve(), args.trials, args.vision, args.seed, workers,
                         args.out / f"workers-{workers}") for workers in (1, 2)]
    one, two = runs
    result = {
        "spec": str(args.spec), "trials": args.trials, "vision": args.vision, "seed": args.seed,
        "cpu_count": os.cpu_count(), "runs": runs,
        "speedup": round(one["wall_s"] / two["wall_s"], 3),
        "same_outcomes": (one["vs_success_rate"], one["no_vs_success_rate"])
        == (two["vs_success_rate"], two["no_vs_success_rate"]),
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"{args.spec.name}: {args.trials} trials, vision {args.vision}, seed {args.seed}, "
          f"{os.cpu_count()} cores")
    for run in runs:
        print(f"  --workers {run['workers']}: {run['wall_s']:8.1f} s wall, median trial "
              f"{run['median_trial_s']} s, load average {run['load_before']} -> {run['load_after']}, "
              f"VS success {run['vs_success_rate']:.2f}")
    print(f"  speedup (workers 1 / workers 2 wall time): {result['speedup']:.2f}x"
          f"{'' if result['same_outcomes'] else '  (the two campaigns disagree on success: check)'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
