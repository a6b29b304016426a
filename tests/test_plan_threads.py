"""Two planners on one World in two threads give the plans they give one after the other.

Each planner gets its own :class:`~taskc.plan.context.PlanningContext` (scratch data, sphere
model, caches) from the shared World, so nothing one planner writes is read by the other. Each
also gets its own constraint graph: the graph's constraints keep a lazily created Pinocchio
data of their own for ``value(q)`` (``State.residual``, ``Transition.leaf_of``), which two
threads must not share.

The thread switch interval is made tiny while the threads run, so that the two planners
interleave between nearly every few Python bytecodes; with the former world-keyed caches
(leaves of every planner on one world evaluating in one shared ``pin.Data``) the plans differ
or fail.
"""

from __future__ import annotations

import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from taskc.graph import build_graph
from taskc.plan.artifact import write_plan
from taskc.plan.planner import plan_world
from taskc.world import build_world

SPECS = Path(__file__).resolve().parents[1] / "specs"
SEEDS = (0, 1)


def _plan_bytes(world, graph, spec: Path, out: Path, seed: int) -> bytes:
    outcome = plan_world(world, graph, spec, out, seed=seed, timeout_s=600.0)
    assert outcome.success, outcome.result.message
    return write_plan(out, outcome.plan).read_bytes()


@pytest.mark.parametrize("name", ["panda_pick_place", "dual_panda_box_flip"])
def test_two_planners_on_one_world_in_two_threads_plan_as_one_after_the_other(name, tmp_path):
    spec = SPECS / f"{name}.yaml"
    world = build_world(spec)
    # built here, one per planner: graph building writes the world's own data
    graphs = [build_graph(world) for _ in SEEDS]

    in_sequence = [_plan_bytes(world, graph, spec, tmp_path / f"sequence-{seed}.json", seed)
                   for graph, seed in zip(graphs, SEEDS, strict=True)]

    start = threading.Barrier(len(SEEDS))

    def run(graph, seed: int) -> bytes:
        start.wait()
        return _plan_bytes(world, graph, spec, tmp_path / f"thread-{seed}.json", seed)

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-5)
    try:
        with ThreadPoolExecutor(max_workers=len(SEEDS)) as pool:
            futures = [pool.submit(run, graph, seed)
                       for graph, seed in zip(graphs, SEEDS, strict=True)]
            in_threads = [future.result() for future in futures]  # a planner's error is raised here
    finally:
        sys.setswitchinterval(interval)

    assert in_sequence[0] != in_sequence[1]  # two different plans, so that a mix-up shows
    assert in_threads == in_sequence
