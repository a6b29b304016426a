"""Planner benchmark on every example spec: success rate, median / p90 search time, time shares.

Usage (repo root): ``.venv/bin/python benchmarks/plan_bench.py [--runs 50] [--quick]``.
Seeds 0..runs-1, 60 s timeout each (issue 4's budget for the handover). The figures
are medians on a noisy 2-core machine: compare runs of one invocation, not across days.
``benchmarks/hpp_peer/race.py`` races the same planner against HPP on its reference scene.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SPECS = ["panda_pick_place", "hpp_panda_box", "dual_panda_box_flip"]


def _ms(value) -> str:
    return "-" if value is None else f"{1000 * value:.1f}"


def main() -> int:
    from taskc.plan.bench import bench_spec

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=50)
    parser.add_argument("--quick", action="store_true", help="10 runs per spec")
    args = parser.parse_args()
    runs = 10 if args.quick else args.runs
    header = (f"{'spec':<22} {'runs':>4} {'solved':>7} {'median ms':>10} {'p90 ms':>8} {'max ms':>8} "
              f"{'nodes':>6} {'proj %':>7} {'coll %':>7} {'arm rad':>8} {'tcp m':>6}")
    print(header)
    print("-" * len(header))
    worst = 1.0
    for name in SPECS:
        result = bench_spec(ROOT / "specs" / f"{name}.yaml", runs, timeout_s=60.0)
        slowest = max((r["plan_time_s"] for r in result["per_run"] if r["success"]), default=None)
        print(f"{name:<22} {result['runs']:>4} {result['success_rate']:>7.0%} {_ms(result['median_time_s']):>10} "
              f"{_ms(result['p90_time_s']):>8} {_ms(slowest):>8} {result['median_nodes'] or 0:>6.0f} "
              f"{100 * result['share_projection']:>7.1f} {100 * result['share_collision']:>7.1f} "
              f"{result['median_arm_path_length_rad'] or 0:>8.2f} {result['median_tcp_path_length_m'] or 0:>6.3f}",
              flush=True)
        worst = min(worst, result["success_rate"])
    return 0 if worst >= 0.98 else 1


if __name__ == "__main__":
    sys.exit(main())
