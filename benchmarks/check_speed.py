"""`taskc check` against the plan's own search time (issue 11: a checker as fast as the planner).

    python benchmarks/check_speed.py              # every example, seeds 0-2
    python benchmarks/check_speed.py --seeds 5 --only dual_panda_box_flip

For each plan: the planner's search time (``plan_time_s``, graph excluded), then the checker's
time split in two: rebuilding the world and graph from the spec (the same work `taskc plan`
reports as ``graph``), and the verification itself (:meth:`PlanChecker.run`: every sample's
constraints, leaf and limits, every interval's collisions at half the validation step).
Prints both ratios to the search time; medians per example. Measurement, not a test: the
machine is shared and noisy, compare ratios measured in one run.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ["panda_pick_place", "hpp_panda_box", "dual_panda_box_flip"]


def measure(spec: Path, seed: int, directory: Path) -> dict | None:
    from taskc.graph import build_graph
    from taskc.plan.check import PlanChecker
    from taskc.plan.planner import plan_spec
    from taskc.world import build_world

    outcome = plan_spec(spec, directory / f"{spec.stem}_{seed}.json", seed=seed)
    if not outcome.success:
        return None
    start = time.perf_counter()
    world = build_world(spec)
    graph = build_graph(world)
    built = time.perf_counter()
    checker = PlanChecker(world, graph, outcome.plan)
    violations = checker.run()
    done = time.perf_counter()
    return {"search_s": outcome.timing["plan_time_s"], "build_s": built - start, "verify_s": done - built,
            "violations": len(violations), "samples": checker.samples, "checks": checker.validator.checks}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--only", choices=EXAMPLES)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for name in [args.only] if args.only else EXAMPLES:
            rows = [r for r in (measure(ROOT / "specs" / f"{name}.yaml", s, Path(tmp)) for s in range(args.seeds))
                    if r is not None]
            for seed, r in enumerate(rows):
                print(f"{name} seed {seed}: search {r['search_s']:.3f} s, check build {r['build_s']:.2f} s + "
                      f"verify {r['verify_s']:.3f} s ({r['samples']} samples, {r['checks']} collision checks, "
                      f"{r['violations']} violations): verify/search {r['verify_s'] / r['search_s']:.2f}")
            ratio = statistics.median(r["verify_s"] / r["search_s"] for r in rows)
            total = statistics.median((r["build_s"] + r["verify_s"]) / r["search_s"] for r in rows)
            print(f"{name}: median verify/search {ratio:.2f}, (build + verify)/search {total:.2f}")


if __name__ == "__main__":
    main()
