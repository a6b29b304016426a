"""Graph build time for growing (grippers, handles, objects), and projector cost per iteration.

    .venv/bin/python benchmarks/graph_build.py [--quick]

Prints a growth table (states, transitions, build time before pruning, time with
pruning for the small cases) and the projector's µs per iteration and success rates
on the HPP reference scene. The issue's bound: 2 grippers x 8 handles x 2 objects
must build in <= 1 s before pruning.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))


def growth(quick: bool) -> None:
    from test_graph_build import make_spec

    from taskc.graph import build_graph, count_grasp_states
    from taskc.world import build_world

    cases = [(1, (1,)), (1, (2,)), (2, (2,)), (2, (2, 2)), (2, (4, 4)), (3, (2, 2))]
    if not quick:
        cases += [(3, (4, 4)), (2, (4, 4, 4))]
    print(f"{'grippers':>8} {'handles':>7} {'objects':>7} {'grasp st':>8} {'states':>7} {'trans':>7} "
          f"{'build ms':>9} {'prune s':>8} {'pruned':>6}")
    with tempfile.TemporaryDirectory() as tmp:
        for ng, handles in cases:
            world = build_world(make_spec(Path(tmp), ng, handles, name=f"g{ng}_{'_'.join(map(str, handles))}"))
            best = float("inf")
            for _ in range(3):
                start = time.perf_counter()
                graph = build_graph(world, prune=False)
                best = min(best, time.perf_counter() - start)
            nh = sum(handles)
            grasp_states = sum(s.kind == "grasp-state" for s in graph.states.values())
            assert grasp_states == count_grasp_states(ng, nh)
            prune_s, pruned = "-", "-"
            if len(graph.states) <= 200:
                start = time.perf_counter()
                pruned_graph = build_graph(world, prune=True)
                prune_s = f"{time.perf_counter() - start:.2f}"
                pruned = str(len(pruned_graph.pruned))
            print(f"{ng:>8} {nh:>7} {len(handles):>7} {grasp_states:>8} {len(graph.states):>7} "
                  f"{len(graph.transitions):>7} {best * 1e3:>9.1f} {prune_s:>8} {pruned:>6}")


def projector() -> None:
    from taskc.graph import Projector, build_graph
    from taskc.world import build_world

    world = build_world(ROOT / "specs" / "hpp_panda_box.yaml")
    graph = build_graph(world, prune=False)
    proj = Projector(world)
    print("\nprojector on hpp_panda_box (threshold 1e-4, 40 iterations, damping 1e-3), 300 random starts:")
    print(f"{'state':<45} {'rows':>4} {'success':>8} {'iters':>6} {'us/iter':>8} {'us/eval':>8} "
          f"{'restarts 20: ok':>15} {'median ms':>9}")
    for name in ["free", "panda/gripper grasps box/handle", "panda/gripper > box/handle | f_pregrasp",
                 "panda/gripper > box/handle | f_intersec", "panda/gripper > box/handle | f_preplace"]:
        state = graph.states[name]
        rng = np.random.default_rng(0)
        starts = [world.random_configuration(rng) for _ in range(300)]
        start = time.perf_counter()
        results = [proj.project(q, state.constraints) for q in starts]
        elapsed = time.perf_counter() - start
        iterations = sum(r.iterations for r in results)
        evaluations = sum(r.evaluations for r in results)
        times = []
        ok = 0
        for q in starts[:100]:
            t = time.perf_counter()
            ok += proj.project(q, state.constraints, rng=rng, restarts=20).success
            times.append(time.perf_counter() - t)
        print(f"{name:<45} {state.dim:>4} {np.mean([r.success for r in results]):>8.2f} "
              f"{iterations / len(results):>6.1f} {elapsed / max(iterations, 1) * 1e6:>8.1f} "
              f"{elapsed / evaluations * 1e6:>8.1f} {ok / 100:>15.2f} {np.median(times) * 1e3:>9.2f}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    growth(args.quick)
    projector()
