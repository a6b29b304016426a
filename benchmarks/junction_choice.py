"""Other junction configurations for a plan's first chain [transit, approach]: what choosing them would
leave to timing (the stretch of issue 13 measured on one idea, not a planner change).

    python benchmarks/junction_choice.py SPEC_NAME [--seed 0] [--draws 40]

The plan's first chain runs ``q0 -> P -> G`` (the transit to the pregrasp junction ``P``, the approach
to the grasp ``G``). Other configurations with the same gripper poses at ``P`` and ``G`` (other
inverse-kinematics branches and the arm's redundancy: random configurations projected on the gripper's
pose at ``G``, then from there on its pose at ``P``), within the joint limits and with both straight
pieces collision-free on their leaves, are drawn; for each, the rest-to-rest time of the two straight
pieces and the lower bound of :mod:`taskc.plan.duration_bound` on any trajectory through
``q0, P', G'``. Printed: the plan's pair and the best of the draws by bound and by the reduction the
bound allows. (``G'`` also starts the next chain, the lift: not counted here.)
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from taskc.graph import build_graph
from taskc.graph.constraints import RelativePose
from taskc.graph.projector import Projector
from taskc.plan.duration_bound import stretch_bound
from taskc.plan.planner import plan_world
from taskc.plan.timing import Profile, _peak_rates, joint_limits
from taskc.plan.trajectory import RobotCoordinates
from taskc.world import build_world

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--draws", type=int, default=40)
    args = parser.parse_args()
    spec = ROOT / "specs" / f"{args.spec}.yaml"
    world = build_world(spec)
    graph = build_graph(world)
    outcome = plan_world(world, graph, spec, Path("/tmp") / "junction_choice.json", seed=args.seed)
    planner, segments = outcome.planner, outcome.plan.segments
    assert segments[1].kind == "grasp", "the plan does not start with a transit and an approach"
    vmax, amax = joint_limits(world)
    coords = RobotCoordinates(world, planner.context.robot_v_index)
    leaves = [planner._leaf(graph.transitions[s.transition], np.asarray(s.q[0])) for s in segments[:2]]
    q0, P, G = (np.asarray(x) for x in (segments[0].q[0], segments[0].q[-1], segments[1].q[-1]))
    frame = world.grippers[next(iter(world.grippers))].frame_id

    def rest_to_rest(a, b) -> float:
        return Profile(*_peak_rates(world.model, [a, b], [0.0, 1.0], vmax, amax)).duration

    def evaluate(p, g) -> tuple[float, float]:
        xs = np.array([q0[coords.q_index], p[coords.q_index], g[coords.q_index]])
        return stretch_bound(xs, vmax[coords.v_index], amax[coords.v_index]), rest_to_rest(q0, p) + rest_to_rest(p, g)

    def collides(leaf, a, b) -> bool:
        planner.validator.use_leaf(leaf.grasped)
        return planner.validator.path_collision([a, b], leaf.follow)

    projector, rng = Projector(world), np.random.default_rng(0)
    pose_g, pose_p = world.frame_pose(G, frame), world.frame_pose(P, frame)
    draws = []
    for _ in range(args.draws):
        start = world.random_configuration(rng)
        for info in world.objects.values():
            start[info.q_slice] = G[info.q_slice]
        g = projector.project(start, [RelativePose("g", world.model, 0, frame, target=pose_g)])
        if not g.success or not world.within_limits(g.q):
            continue
        p = projector.project(g.q, [RelativePose("p", world.model, 0, frame, target=pose_p)])
        if not p.success or not world.within_limits(p.q) or collides(leaves[1], p.q, g.q) \
                or collides(leaves[0], q0, p.q):
            continue
        draws.append(evaluate(p.q, g.q))
    bound, r2r = evaluate(P, G)
    print(f"{args.spec} seed {args.seed}: the plan's P, G: rest to rest {r2r:.3f} s, bound {bound:.3f} s "
          f"(allows {100 * (1 - bound / r2r):.1f} %)")
    if not draws:
        print("no valid draw")
        return
    fastest = min(draws)
    ratio = max(draws, key=lambda d: 1 - d[0] / d[1])
    print(f"{len(draws)} valid draws of {args.draws}; lowest bound {fastest[0]:.3f} s "
          f"(rest to rest {fastest[1]:.3f} s, "
          f"allows {100 * (1 - fastest[0] / fastest[1]):.1f} %, {100 * (1 - fastest[0] / r2r):.1f} % under the plan's "
          f"rest to rest); largest share {100 * (1 - ratio[0] / ratio[1]):.1f} % (bound {ratio[0]:.3f}, rest to rest "
          f"{ratio[1]:.3f} s)")


if __name__ == "__main__":
    main()
