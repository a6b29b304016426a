"""Evidence for the humanoid (issue 12): plan, check and compile a legged spec on many seeds.

    nice -n 10 .venv/bin/python benchmarks/humanoid_evidence.py specs/talos_box_flip.yaml \
        --seeds 0-19 -o out/humanoid

For each seed: ``taskc plan`` (the spec's timeout), ``taskc check`` on the plan file, ``taskc compile``
of it (which segments are visual servoing: the first grasp, the approach, and any grasp or release of a
change of hands). Prints one line per seed and a summary; writes ``results.json`` in the output directory.
Wall-clock and CPU times are both recorded: the machine is shared, and a plan's wall time there
says as much about the load as about the planner.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path


def seed_range(text: str) -> list[int]:
    """``"0-19"`` or ``"3,5,8"`` -> seeds."""
    if "-" in text:
        first, last = (int(x) for x in text.split("-", 1))
        return list(range(first, last + 1))
    return [int(x) for x in text.split(",")]


def one_seed(spec: Path, seed: int, out: Path, max_samples: int) -> dict:
    from taskc.control import compile_bundle, write_bundle
    from taskc.plan.artifact import write_plan
    from taskc.plan.check import check_plan
    from taskc.plan.planner import plan_spec

    plan_path = out / f"plan-{seed}.json"
    wall, cpu = time.perf_counter(), time.process_time()
    outcome = plan_spec(spec, plan_path, seed=seed)
    row = {"seed": seed, "success": bool(outcome.success), "search_s": outcome.result.plan_time_s,
           "plan_wall_s": time.perf_counter() - wall, "plan_cpu_s": time.process_time() - cpu,
           "iterations": outcome.result.stats.iterations}
    if not outcome.success:
        row["message"] = str(getattr(outcome.result, "message", ""))[:300]
        return row
    row["segments"] = len(outcome.plan.segments)
    row["samples"] = sum(len(s.times) for s in outcome.plan.segments)
    row["duration_s"] = float(outcome.plan.segments[-1].times[-1] - outcome.plan.segments[0].times[0])
    write_plan(plan_path, outcome.plan)
    if row["samples"] > max_samples:
        row["violations"] = [f"not checked: {row['samples']} samples ({row['duration_s']:.0f} s of motion)"]
        return row
    start = time.perf_counter()
    violations, _ = check_plan(plan_path)
    row["check_s"] = time.perf_counter() - start
    row["violations"] = [v.format() for v in violations][:5]
    start = time.perf_counter()
    bundle = compile_bundle(plan_path)
    write_bundle(bundle, out / f"bundle-{seed}")
    row["compile_s"] = time.perf_counter() - start
    row["vs_segments"] = [f"{s.index}:{s.kind}" for s in bundle.segments if s.visual_servoing.used]
    grasps = [s for s in bundle.segments if s.kind == "grasp"]
    row["approach_vs"] = bool(grasps) and grasps[0].visual_servoing.used
    # a change of hands: a grasp or release of the object another gripper holds at the segment's start
    changes = [s for s in bundle.segments if s.kind in ("grasp", "release")
               and any(g != s.roles.gripper for g, _ in s.roles.held_at_start)]
    row["hand_change_vs"] = any(s.visual_servoing.used for s in changes)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec", type=Path)
    parser.add_argument("--seeds", default="0-19")
    parser.add_argument("-o", "--out", type=Path, default=Path("out/humanoid"))
    parser.add_argument("--max-samples", type=int, default=20000,
                        help="plans with more samples are not checked (nor compiled): counted as not checked")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    rows = json.loads((args.out / "results.json").read_text()) if (args.out / "results.json").is_file() else []
    done = {r["seed"] for r in rows}
    for seed in [s for s in seed_range(args.seeds) if s not in done]:
        row = one_seed(args.spec, seed, args.out, args.max_samples)
        rows.append(row)
        print(json.dumps({k: (round(v, 3) if isinstance(v, float) else v) for k, v in row.items()}), flush=True)
        (args.out / "results.json").write_text(json.dumps(rows, indent=1))
    solved = [r for r in rows if r["success"]]
    checked = [r for r in solved if not r["violations"]]
    walls = [r["search_s"] for r in solved]
    cpus = [r["plan_cpu_s"] for r in solved]
    print(f"solved {len(solved)}/{len(rows)}, check clean {len(checked)}/{len(solved)}, compiled "
          f"{sum('compile_s' in r for r in solved)}; search median {statistics.median(walls):.1f} s "
          f"(max {max(walls):.1f}), plan_spec CPU median {statistics.median(cpus):.1f} s" if solved
          else "nothing solved")
    compiled = [r for r in solved if "compile_s" in r]
    if compiled:
        print(f"visual servoing: the first grasp (approach) on {sum(r['approach_vs'] for r in compiled)}/"
              f"{len(compiled)} bundles, a change of hands on {sum(r['hand_change_vs'] for r in compiled)}")


if __name__ == "__main__":
    main()
