"""`taskc check` against the plan's own search time, on every suite scene (issue 11: a checker as
fast as the planner; target: check <= 2x search).

    python benchmarks/check_bench.py                         # every scene, seeds 0-2
    python benchmarks/check_bench.py --scenes panda_kitchen --seeds 1 --json out.json
    python benchmarks/check_bench.py --list
    python benchmarks/check_bench.py --before 31c44ef --before-cap 600  # and the checker of then

Scenes: the examples (``specs/*.yaml``), HPP's suite (``specs/hpp_benchmark/*.yaml``), the mobile
bases (``specs/mobile/*.yaml``) and the generated kitchen (``specs/kitchen/panda_kitchen.yaml``,
about 5,000 mesh pairs). Per scene the
world and graph are built once (the same work both `taskc plan` and `taskc check` do first,
reported as ``build_s``); per seed the planner plans (``search_s`` = the plan's
``plan_time_s``), then a fresh :class:`~taskc.plan.check.PlanChecker` checks the plan:
``check_s`` = its setup (planning context, sphere model, motion bounds) + its run, split into
samples on their leaf, limits and collisions (of which coal between samples). ``ratio`` =
``check_s / search_s``. Medians and maxima per scene. Measurement, not a test: the machine is
shared; search and check of one seed run back to back, so their ratio is the figure to compare.

``--before REV`` also checks each plan with ``taskc/plan/check.py`` as it was at git revision
``REV`` (loaded as a module of its own on today's world, graph and validator: the checker's
algorithm of then), stopped after ``--before-cap`` seconds (then reported as at least that).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "specs"


#: Folders of suite scenes under specs/ ("" = the examples); faults/ and generality/ are not scenes.
SUITE = ("", "hpp_benchmark", "mobile", "kitchen")


def scenes() -> dict[str, Path]:
    return {p.stem: p for folder in SUITE for p in sorted((SPECS / folder).glob("*.yaml"))}


def checker_of_revision(revision: str, directory: Path):
    """The ``PlanChecker`` class of ``taskc/plan/check.py`` at git ``revision``."""
    text = subprocess.run(["git", "-C", str(ROOT), "show", f"{revision}:taskc/plan/check.py"],
                          capture_output=True, text=True, check=True).stdout
    path = directory / f"check_{revision}.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location(f"check_{revision}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module.PlanChecker


class _Capped(Exception):
    pass


def time_before(checker_class, world, graph, plan, cap: float) -> tuple[float, int | None]:
    """(seconds, violations) of the earlier checker on ``plan``; (cap, None) if stopped there."""
    def stop(*_):
        raise _Capped

    previous = signal.signal(signal.SIGALRM, stop)
    signal.setitimer(signal.ITIMER_REAL, cap)
    start = time.perf_counter()
    try:
        violations = checker_class(world, graph, plan).run()
        return time.perf_counter() - start, len(violations)
    except _Capped:
        return cap, None
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def measure_seed(world, graph, spec: Path, seed: int, directory: Path, timeout: float,
                 before=None) -> dict:
    from taskc.plan.check import PlanChecker
    from taskc.plan.planner import plan_world

    outcome = plan_world(world, graph, spec, directory / f"{spec.stem}_{seed}.json", seed=seed,
                         timeout_s=timeout)
    row = {"seed": seed, "solved": bool(outcome.success)}
    if not outcome.success:
        return row
    start = time.perf_counter()
    checker = PlanChecker(world, graph, outcome.plan)
    setup = time.perf_counter() - start
    violations = checker.run()
    check = time.perf_counter() - start
    search = outcome.timing["plan_time_s"]
    row.update({"search_s": search, "check_s": check, "setup_s": setup, "ratio": check / search,
                **{k: v for k, v in checker.timing.items()}, "violations": len(violations),
                "samples": checker.samples, "pair_bounds": checker.pair_bounds,
                "collision_checks": checker.collision_checks,
                "first_violation": violations[0].format() if violations else None})
    if before is not None:
        checker_class, cap = before
        seconds, count = time_before(checker_class, world, graph, outcome.plan, cap)
        row.update({"before_check_s": seconds, "before_capped": count is None,
                    "before_violations": count, "before_ratio": seconds / search})
    return row


def measure_scene(name: str, spec: Path, seeds: list[int], timeout: float, directory: Path,
                  before=None) -> dict:
    from taskc.graph import build_graph
    from taskc.world import build_world

    start = time.perf_counter()
    world = build_world(spec)
    graph = build_graph(world)
    build = time.perf_counter() - start
    rows = []
    for seed in seeds:
        row = measure_seed(world, graph, spec, seed, directory, timeout, before)
        rows.append(row)
        print(_row_text(name, row), file=sys.stderr, flush=True)
    solved = [r for r in rows if r["solved"]]

    def median(key):
        return statistics.median(r[key] for r in solved) if solved else math.nan

    summary = {}
    if before is not None and solved:
        summary = {"median_before_check_s": median("before_check_s"),
                   "median_before_ratio": median("before_ratio")}
    return {"scene": name, "spec": str(spec.relative_to(ROOT)), **summary,
            "pairs": len(world.collision_model.collisionPairs), "build_s": build,
            "runs": len(rows), "solved": len(solved),
            "median_search_s": median("search_s"), "median_check_s": median("check_s"),
            "median_ratio": median("ratio"),
            "max_ratio": max((r["ratio"] for r in solved), default=math.nan),
            "all_clean": all(r["violations"] == 0 for r in solved), "rows": rows}


def _row_text(name: str, r: dict) -> str:
    if not r["solved"]:
        return f"{name} seed {r['seed']}: not solved"
    before = ""
    if "before_check_s" in r:
        at_least = ">= " if r["before_capped"] else ""
        before = (f"; before: check {at_least}{r['before_check_s']:.3f} s, ratio "
                  f"{at_least}{r['before_ratio']:.2f}, {r['before_violations']} violations")
    return (f"{name} seed {r['seed']}: search {r['search_s']:.3f} s, check {r['check_s']:.3f} s "
            f"(setup {r['setup_s']:.3f}, leaf {r['leaf_s']:.3f}, limits {r['limits_s']:.3f}, "
            f"collisions {r['collision_s']:.3f} of which between samples {r['between_s']:.3f}; "
            f"{r['samples']} samples, {r['pair_bounds']} pair bounds, {r['violations']} violations)"
            f": ratio {r['ratio']:.2f}{before}")


def _clean(value):
    """JSON without NaN (null instead)."""
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_clean(v) for v in value]
    return value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", help="comma-separated scene names (default: all; see --list)")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=120.0, help="per-plan search timeout (s)")
    parser.add_argument("--json", nargs="?", const="-", metavar="FILE",
                        help="print one JSON object (or write it to FILE)")
    parser.add_argument("--list", action="store_true", help="print the scene names and exit")
    parser.add_argument("--before", metavar="REV", help="also time the checker of git revision REV")
    parser.add_argument("--before-cap", type=float, default=600.0, help="seconds per plan for it")
    args = parser.parse_args()
    available = scenes()
    if args.list:
        print("\n".join(available))
        return
    names = args.scenes.split(",") if args.scenes else list(available)
    unknown = [n for n in names if n not in available]
    if unknown:
        parser.error(f"unknown scene(s) {', '.join(unknown)}; known: {', '.join(available)}")
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    with tempfile.TemporaryDirectory() as tmp:
        before = None if args.before is None else \
            (checker_of_revision(args.before, Path(tmp)), args.before_cap)
        results = [measure_scene(n, available[n], seeds, args.timeout, Path(tmp), before)
                   for n in names]
    document = _clean({"seeds": seeds, "target_ratio": 2.0, "scenes": results})
    if args.json == "-":
        print(json.dumps(document, indent=2))
    elif args.json:
        Path(args.json).write_text(json.dumps(document, indent=2) + "\n")
    if args.json != "-":
        print(f"{'scene':24s} {'pairs':>6s} {'solved':>7s} {'search':>9s} {'check':>9s} "
              f"{'ratio':>6s} {'max':>6s}  clean")
        for r in results:
            print(f"{r['scene']:24s} {r['pairs']:6d} {r['solved']:3d}/{r['runs']:<3d} "
                  f"{r['median_search_s']:8.3f}s {r['median_check_s']:8.3f}s "
                  f"{r['median_ratio']:6.2f} {r['max_ratio']:6.2f}  {r['all_clean']}")


if __name__ == "__main__":
    main()
