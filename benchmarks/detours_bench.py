"""Useless manipulation cycles: segments and executed duration per seed, with and without the
detour pass (taskc.plan.detours) that runs before the shortcut.

    python benchmarks/detours_bench.py [SPEC ...] [--seeds 20] [--json OUT]

Per seed: the search's raw path (segments, grasps, puts), then the plan with the pass (detours
removed, segments, executed duration) and without it (shortcut and timing on the raw path),
and the pass's wall time. Plans with the pass are the ones ``taskc plan`` writes.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from taskc.graph import build_graph
from taskc.plan.context import PlanningContext
from taskc.plan.detours import remove_detours
from taskc.plan.mrrt import ManipulationRRT
from taskc.plan.postprocess import _assemble, _segments_of, piece_follower
from taskc.plan.shortcut import shortcut
from taskc.plan.straighten import straighten_transports
from taskc.world import build_world

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SPECS = [ROOT / "specs" / "hpp_panda_box.yaml", ROOT / "specs" / "dual_panda_box_flip.yaml"]


def _kinds(graph, pieces) -> list[str]:
    return [graph.transitions[group[0].transition].kind for group in _segments_of(pieces)]


def _duration(world, graph, planner, pieces, spec) -> tuple[int, float]:
    """Segments and executed duration of ``pieces`` after what follows the detour pass in ``taskc plan``."""
    pieces, _ = shortcut(planner, pieces, world.spec.planner.shortcut_iterations)
    pieces, _ = straighten_transports(planner, pieces, piece_follower(planner))
    plan, _, _ = _assemble(world, graph, planner, pieces, spec, ROOT / "out" / "detours.json")
    return len(plan.segments), plan.duration_s


def measure(spec: Path, seed: int, world, graph) -> dict | None:
    planner = ManipulationRRT(world, graph, seed=seed, timeout_s=60.0, context=PlanningContext(world))
    result = planner.solve()
    if not result.success:
        return None
    raw = result.pieces
    kinds = _kinds(graph, raw)
    start = time.perf_counter()
    pieces, removed = remove_detours(planner, raw)
    pass_time = time.perf_counter() - start
    segments, duration = _duration(world, graph, planner, pieces, spec)
    without_segments, without_duration = _duration(world, graph, planner, raw, spec)
    return {"seed": seed, "raw_segments": len(kinds), "raw_grasps": kinds.count("grasp"),
            "raw_puts": kinds.count("put"), "detours_removed": removed, "segments": segments,
            "duration_s": duration, "segments_without_pass": without_segments,
            "duration_without_pass_s": without_duration, "pass_time_s": pass_time}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("specs", nargs="*", type=Path, default=DEFAULT_SPECS)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    report = {}
    for spec in args.specs:
        world = build_world(spec)
        graph = build_graph(world)
        rows = [row for seed in range(args.seeds) if (row := measure(spec, seed, world, graph))]
        report[spec.stem] = rows
        print(f"\n{spec.stem}: {len(rows)}/{args.seeds} planned")
        print("seed  raw seg  grasps  puts  removed  segments  duration s  | without pass: seg  duration s"
              "  | pass ms")
        for r in rows:
            print(f"{r['seed']:4d}  {r['raw_segments']:7d}  {r['raw_grasps']:6d}  {r['raw_puts']:4d}  "
                  f"{r['detours_removed']:7d}  {r['segments']:8d}  {r['duration_s']:10.3f}  | "
                  f"{r['segments_without_pass']:17d}  {r['duration_without_pass_s']:10.3f}  | "
                  f"{1e3 * r['pass_time_s']:7.1f}")
        if rows:
            print(f"median duration {statistics.median(r['duration_s'] for r in rows):.3f} s with the pass, "
                  f"{statistics.median(r['duration_without_pass_s'] for r in rows):.3f} s without; "
                  f"max segments {max(r['segments'] for r in rows)} vs "
                  f"{max(r['segments_without_pass'] for r in rows)}; "
                  f"median pass time {1e3 * statistics.median(r['pass_time_s'] for r in rows):.1f} ms")
    if args.json:
        args.json.write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
