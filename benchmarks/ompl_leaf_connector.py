"""Should OMPL join two trees inside a leaf where the straight piece collides? (issue 11, measured)

M-RRT connects a new node to the nearest nodes of the other trees that could share its leaf
with one straight piece (`ManipulationRRT._try_connect`). Where that piece collides, this
benchmark lets OMPL 2.0.1 try, inside the same leaf, before giving up:

* a leaf that needs no projection (free motion, transport with a rigid grasp: the objects
  follow the robots exactly): RRTConnect on the robot joints, validity = the planner's own
  check on the leaf (`PathValidator.is_free_fast` of `Leaf.follow(q)`), then
  `simplifySolution`; each segment of OMPL's path is then validated continuously by the
  planner's validator and becomes a straight piece (intermediate nodes on the leaf), so a
  returned plan is certified exactly as the others;
* a leaf that needs projection (masked grasps, lifts): not tried (OMPL's ProjectedStateSpace
  with Python callbacks costs 0.3-1.6 s per query, FACTS.md; counted as `constrained`).

Only loops (a transition from a state to itself: transit and transport) are tried, since the
intermediate nodes must lie in the connection's state. Both planners, with and without the
connector, run on the same seeds in one run:

    .venv/bin/python benchmarks/ompl_leaf_connector.py [--seeds 10] [--timeout 60]
        [--specs generality/swap,generality/flip,dual_panda_box_flip] [--budget 0.2]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def connector_planner_class():
    from taskc.plan.mrrt import ManipulationRRT
    from taskc.plan.path import PathResult

    class OmplConnectorRRT(ManipulationRRT):
        """M-RRT whose failed loop connections get one OMPL RRTConnect try inside the leaf."""

        budget_s = 0.2

        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.ompl = {"tried": 0, "solved": 0, "constrained": 0, "time_s": 0.0, "rejected": 0}

        def _try_connect(self, a, b) -> bool:
            before = {n: t.failures["collision"] for n, t in self.stats.transitions.items()}
            if super()._try_connect(a, b):
                return True
            failed = [n for n, t in self.stats.transitions.items()
                      if t.failures["collision"] > before.get(n, 0)]
            for name in failed:
                transition = self.graph.transitions[name]
                if transition.source != transition.target:
                    continue
                if self._ompl_connect(transition, a, b):
                    return True
            return False

        def _ompl_connect(self, transition, a, b) -> bool:
            leaf = self._leaf(transition, a.q)
            if leaf.needs_projection:
                self.ompl["constrained"] += 1
                return False
            self.validator.use_leaf(leaf.grasped)
            start = time.perf_counter()
            waypoints = _rrt_connect(self, leaf, a.q, b.q, self.budget_s)
            self.ompl["tried"] += 1
            if waypoints is None:
                self.ompl["time_s"] += time.perf_counter() - start
                return False
            nodes = [a] + [self._add_node(q, transition.source, a.tree, a) for q in waypoints[1:-1]] + [b]
            for first, second in zip(nodes, nodes[1:], strict=False):
                if self.validator.path_collision([first.q, second.q], leaf.follow):
                    self.ompl["rejected"] += 1  # OMPL's discrete check missed a collision
                    self.ompl["time_s"] += time.perf_counter() - start
                    return False
            for first, second in zip(nodes, nodes[1:], strict=False):
                self._add_edge(first, second, transition.name,
                               PathResult(True, [first.q, second.q], [0.0, 1.0], "", 0))
            self.parent[self._find(b.tree)] = self._find(a.tree)
            self.ompl["solved"] += 1
            self.stats.connections_made += 1
            self.ompl["time_s"] += time.perf_counter() - start
            return True

    return OmplConnectorRRT


def _rrt_connect(planner, leaf, qa, qb, budget_s):
    """Robot-joint waypoints from ``qa`` to ``qb`` on ``leaf`` (objects following), or None."""
    from ompl import base as ob
    from ompl import geometric as og

    world = planner.world
    joints = np.flatnonzero(planner.robot_q_mask)
    space = ob.RealVectorStateSpace(len(joints))
    bounds = ob.RealVectorBounds(len(joints))
    for i, index in enumerate(joints):
        bounds.setLow(i, float(world.lower[index]))
        bounds.setHigh(i, float(world.upper[index]))
    space.setBounds(bounds)
    space.setLongestValidSegmentFraction(0.005)
    setup = og.SimpleSetup(space)
    q = np.array(qa, dtype=float)

    def valid(state):
        for i, index in enumerate(joints):
            q[index] = state[i]
        return planner.validator.is_free_fast(leaf.follow(q.copy()))

    setup.setStateValidityChecker(valid)
    start, goal = space.allocState(), space.allocState()
    for i, index in enumerate(joints):
        start[i] = float(qa[index])
        goal[i] = float(qb[index])
    setup.setStartAndGoalStates(start, goal)
    setup.setPlanner(og.RRTConnect(setup.getSpaceInformation()))
    if not setup.solve(budget_s) or not setup.haveExactSolutionPath():
        return None
    setup.simplifySolution()
    path = setup.getSolutionPath()
    out = []
    for k in range(path.getStateCount()):
        state = path.getState(k)
        point = np.array(qa, dtype=float)
        for i, index in enumerate(joints):
            point[index] = state[i]
        out.append(leaf.follow(point))
    out[0], out[-1] = np.array(qa, dtype=float), np.array(qb, dtype=float)
    return out


def main() -> int:
    from ompl import util as ou

    from taskc.graph import build_graph
    from taskc.plan.context import PlanningContext
    from taskc.plan.mrrt import ManipulationRRT
    from taskc.world import build_world

    ou.setLogLevel(ou.LOG_ERROR)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--timeout", type=float, default=60.0)
    parser.add_argument("--budget", type=float, default=0.2, help="OMPL time per connection (s)")
    parser.add_argument("--specs", default="generality/swap,generality/flip,dual_panda_box_flip")
    args = parser.parse_args()
    with_ompl = connector_planner_class()
    with_ompl.budget_s = args.budget
    print(f"{'spec':<24} {'planner':<8} {'solved':>7} {'median s':>9} {'p90 s':>7} {'OMPL tried':>10} "
          f"{'solved':>7} {'rejected':>8} {'constrained':>11} {'OMPL s/run':>10}")
    for name in args.specs.split(","):
        world = build_world(ROOT / "specs" / f"{name}.yaml")
        graph = build_graph(world)
        context = PlanningContext(world)
        for label, cls in (("M-RRT", ManipulationRRT), ("+OMPL", with_ompl)):
            times, solved, counters = [], 0, []
            for seed in range(args.seeds):
                planner = cls(world, graph, seed=seed, timeout_s=args.timeout, context=context)
                result = planner.solve()
                solved += result.success
                if result.success:
                    times.append(result.plan_time_s)
                counters.append(getattr(planner, "ompl", None))
            ompl = [c for c in counters if c]
            total = {k: sum(c[k] for c in ompl) for k in ("tried", "solved", "rejected", "constrained", "time_s")} \
                if ompl else None
            median = f"{np.median(times):.2f}" if times else "-"
            p90 = f"{np.quantile(times, 0.9):.2f}" if times else "-"
            extra = (f"{total['tried']:>10} {total['solved']:>7} {total['rejected']:>8} {total['constrained']:>11} "
                     f"{total['time_s'] / len(ompl):>10.2f}") if total else ""
            print(f"{name:<24} {label:<8} {solved:>3}/{args.seeds:<3} {median:>9} {p90:>7} {extra}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
