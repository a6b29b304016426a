"""Should free-motion segments go through OMPL? A measurement (issue 4: "use OMPL where it serves").

On each example spec's free state, random pairs of collision-free arm configurations (the
objects at their initial placement) are joined two ways:

* taskc: the planner's own move, one straight joint-space piece validated continuously
  (``PathValidator.path_collision``), which is what M-RRT tries first on every extension;
* OMPL 2.0.1: RRTConnect on the arm joints with the World's collision check as validity
  checker (resolution 0.5 % of the space extent), then ``simplifySolution``.

It prints, per spec, the median time of each, the share of queries the straight piece
solves alone, and OMPL's median time on the queries where the straight piece fails.
Usage: ``.venv/bin/python benchmarks/ompl_free_motion.py [--queries 30]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SPECS = ["panda_pick_place", "hpp_panda_box"]


def _free_arm_configuration(world, q_base, arm, rng):
    while True:
        q = q_base.copy()
        q[arm] = rng.uniform(world.lower[arm], world.upper[arm])
        if world.is_collision_free(q):
            return q


def _ompl_query(world, q_base, arm, q_start, q_goal, timeout_s=5.0):
    from ompl import base as ob
    from ompl import geometric as og

    space = ob.RealVectorStateSpace(len(arm))
    bounds = ob.RealVectorBounds(len(arm))
    for i, index in enumerate(arm):
        bounds.setLow(i, float(world.lower[index]))
        bounds.setHigh(i, float(world.upper[index]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    q = q_base.copy()

    def valid(state):
        for i, index in enumerate(arm):
            q[index] = state[i]
        return world.is_collision_free(q)

    setup.setStateValidityChecker(valid)
    space.setLongestValidSegmentFraction(0.005)
    start, goal = space.allocState(), space.allocState()
    for i, index in enumerate(arm):
        start[i] = float(q_start[index])
        goal[i] = float(q_goal[index])
    setup.setStartAndGoalStates(start, goal)
    setup.setPlanner(og.RRTConnect(setup.getSpaceInformation()))
    begin = time.perf_counter()
    solved = setup.solve(timeout_s)
    if solved:
        setup.simplifySolution()
    return bool(solved), time.perf_counter() - begin


def main() -> int:
    from ompl import util as ou

    from taskc.plan.context import PlanningContext
    from taskc.plan.validation import PathValidator
    from taskc.world import build_world

    ou.setLogLevel(ou.LOG_WARN)

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--queries", type=int, default=30)
    parser.add_argument("--quick", action="store_true", help="10 queries per spec")
    args = parser.parse_args()
    queries = 10 if args.quick else args.queries
    print(f"{'spec':<18} {'queries':>7} {'straight ok':>11} {'straight ms':>11} {'OMPL ms (all)':>13} "
          f"{'OMPL ms (straight failed)':>25}")
    for name in SPECS:
        world = build_world(ROOT / "specs" / f"{name}.yaml")
        validator = PathValidator(PlanningContext(world), world.spec.planner.validation_step)
        validator.use_leaf({})
        q_base = world.initial_configuration()
        arm = np.array([i for i in world.robot_q[world.spec.robots[0].name] if i not in world.locked_q])
        rng = np.random.default_rng(0)
        straight_times, straight_ok, ompl_times, ompl_when_failed = [], [], [], []
        for _ in range(queries):
            q_a = _free_arm_configuration(world, q_base, arm, rng)
            q_b = _free_arm_configuration(world, q_base, arm, rng)
            begin = time.perf_counter()
            collides = validator.path_collision([q_a, q_b])
            straight_times.append(time.perf_counter() - begin)
            straight_ok.append(not collides)
            solved, seconds = _ompl_query(world, q_base, arm, q_a, q_b)
            if solved:
                ompl_times.append(seconds)
                if collides:
                    ompl_when_failed.append(seconds)
        failed = f"{1000 * np.median(ompl_when_failed):.1f}" if ompl_when_failed else "-"
        print(f"{name:<18} {queries:>7} {np.mean(straight_ok):>11.0%} {1000 * np.median(straight_times):>11.2f} "
              f"{1000 * np.median(ompl_times):>13.1f} {failed:>25}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
