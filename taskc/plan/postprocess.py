"""After the search: detours, shortcut, straightening, timing and the plan artifact, with the path metrics.

``finish_plan`` turns the pieces the Manipulation RRT found (straight pieces on the leaves of
the constraint graph, in the world's configuration layout) into a :class:`Plan`: it removes
useless cycles through other states (:mod:`taskc.plan.detours`), re-chooses the junction
configurations next to contact pieces on their neighbour's branch (:mod:`taskc.plan.junctions`),
shortens runs of pieces
(random shortcut, :mod:`taskc.plan.shortcut`), carries transports along Cartesian lines
(:mod:`taskc.plan.straighten`), groups consecutive pieces of one transition into a segment,
times the pieces under the joint velocity and acceleration limits (chains of pieces without a
required stop as one trajectory, :mod:`taskc.plan.trajectory`; the rest rest to rest,
:mod:`taskc.plan.timing`) and measures the path before and after.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from taskc.plan.artifact import (
    JointLimits,
    Junction,
    Plan,
    PlanMetrics,
    PlanSegment,
    PlanStart,
    PlanStats,
    spec_reference,
)
from taskc.plan.dense_chain import split_dense_chains, time_dense_chain
from taskc.plan.detours import remove_detours
from taskc.plan.junctions import rechoose_junctions
from taskc.plan.shortcut import shortcut
from taskc.plan.straighten import straighten_transports
from taskc.plan.timing import joint_limits, rest_to_rest_duration, time_piece
from taskc.plan.trajectory import ChainPiece, RobotCoordinates, split_chains, time_chain
from taskc.world.world import v_names


def path_metrics(world, pieces, follow_of=None, max_step: float = 0.01) -> dict:
    """Arm joint length (sum of L2 steps over robot joints), gripper-frame length, object travel.

    Pieces are resampled so that no robot joint moves more than ``max_step`` rad between two
    samples (a straight piece is stored by its two ends only); ``follow_of(piece)`` gives the
    function that puts the objects on the piece's leaf (without it, grasped objects' travel
    is only counted at the stored points).
    """
    model, data = world.model, world.model.createData()
    robot_q = np.zeros(world.nq, dtype=bool)
    for indices in world.robot_q.values():
        robot_q[indices] = True
    for index in world.locked_q:
        robot_q[index] = False
    joint = tcp = 0.0
    objects = {name: 0.0 for name in world.objects}
    frames = [g.frame_id for g in world.grippers.values()]
    previous = None
    for piece in pieces:
        follow = follow_of(piece) if follow_of is not None else None
        samples = [piece.qs[0]]
        for qa, qb in zip(piece.qs[:-1], piece.qs[1:], strict=False):
            n = max(1, int(np.ceil(np.max(np.abs((qb - qa)[robot_q]), initial=0.0) / max_step)))
            for k in range(1, n + 1):
                q = qb if k == n else pin.interpolate(model, qa, qb, k / n)
                samples.append(follow(q) if (follow is not None and k < n) else q)
        for q in samples:
            pin.framesForwardKinematics(model, data, q)
            points = [data.oMf[f].translation.copy() for f in frames]
            if previous is not None:
                q0, p0 = previous
                joint += float(np.linalg.norm((q - q0)[robot_q]))
                tcp += sum(float(np.linalg.norm(a - b)) for a, b in zip(points, p0, strict=False))
                for name, info in world.objects.items():
                    objects[name] += float(np.linalg.norm(q[info.q_slice][:3] - q0[info.q_slice][:3]))
            previous = (q, points)
    return {"arm_path_length_rad": joint, "tcp_path_length_m": tcp,
            "object_path_length_m": objects}


def piece_follower(planner):
    """``follow_of`` for :func:`path_metrics`: the leaf of each piece of ``planner``'s graph."""
    def follow_of(piece):
        return planner._leaf(planner.graph.transitions[piece.transition], piece.qs[0]).follow
    return follow_of


def finish_plan(world, graph, planner, pieces, spec_path, out_path) -> tuple[Plan, dict, float]:
    """Shortcut, time and assemble ``pieces`` into a plan; returns the plan (its metrics filled
    in), the metrics and the wall time spent here (the plan's ``optimize_time_s``)."""
    start = time.perf_counter()
    raw_metrics = path_metrics(world, pieces, piece_follower(planner))
    pieces, detours = remove_detours(planner, pieces)
    pieces, rechosen = rechoose_junctions(planner, pieces)
    pieces, merges = shortcut(planner, pieces, world.spec.planner.shortcut_iterations)
    pieces, straightened = straighten_transports(planner, pieces, piece_follower(planner))
    plan, counts, chain_time_s = _assemble(world, graph, planner, pieces, spec_path, out_path)
    optimize_time_s = time.perf_counter() - start
    metrics = path_metrics(world, pieces, piece_follower(planner))
    metrics["raw_arm_path_length_rad"] = raw_metrics["arm_path_length_rad"]
    metrics["shortcut_merges"] = merges
    metrics["detours_removed"] = detours
    metrics["transports_straightened"] = straightened
    metrics["duration_s"] = plan.duration_s
    metrics.update(counts)
    plan = plan.model_copy(update={"metrics": PlanMetrics(**metrics)})
    # wall clock, not in the plan file: what timing across pieces added to optimize_time_s
    metrics["chain_timing_time_s"] = chain_time_s
    # not in the plan file either (its metrics keep their keys): junctions re-chosen on the branch of
    # their contact neighbour (:mod:`taskc.plan.junctions`)
    metrics["junctions_rechosen"] = rechosen
    return plan, metrics, optimize_time_s


def _timed_pieces(world, graph, planner, groups, vmax, amax):
    """Per piece (in path order), its timed samples (times from the piece's start, qs, vs);
    plus the rest-to-rest duration, the number of chains timed across pieces and that of
    chains left rest to rest, and the wall time of the chain timing alone.

    Every piece's rest-to-rest duration is the reference (:func:`rest_to_rest_duration`); each
    chain (:mod:`taskc.plan.trajectory`) is timed as one trajectory, kept when valid and
    faster; the pieces no chain took are timed rest to rest (:func:`time_piece`).
    """
    chain_pieces, durations, ss = [], [], []
    for index, group in enumerate(groups):
        transition = graph.transitions[group[0].transition]
        for piece in group:
            leaf = planner._leaf(transition, piece.qs[0])
            chain_pieces.append(ChainPiece(index, transition.kind, leaf, piece.qs))
            durations.append(rest_to_rest_duration(world, leaf, piece.qs, piece.ss, vmax, amax))
            ss.append(piece.ss)
    start = time.perf_counter()
    coords = RobotCoordinates(world, planner.context.robot_v_index)
    kinds = [graph.transitions[group[0].transition].kind for group in groups]
    # chains of several pieces (a lone piece of dense points is timed along them by time_piece); a
    # floating-base robot's whole-body pieces as dense chains
    split = split_chains(chain_pieces, kinds, coords) if coords.ok else split_dense_chains(chain_pieces, kinds)
    chains = [c for c in split if len(c) > 1]
    timed: list = [None] * len(chain_pieces)
    fallbacks = 0
    for chain in chains:
        pieces_of = [chain_pieces[k] for k in chain]
        result = time_chain(world, pieces_of, coords, vmax, amax, planner.validator) if coords.ok \
            else time_dense_chain(world, pieces_of, vmax, amax, planner.validator)
        if result is None or sum(r[0][-1] for r in result) >= sum(durations[k] for k in chain):
            fallbacks += 1
            continue
        for k, piece in zip(chain, result, strict=True):
            timed[k] = piece
    chain_time_s = time.perf_counter() - start
    for k, piece in enumerate(chain_pieces):
        if timed[k] is None:
            rest = time_piece(world, piece.leaf, piece.qs, ss[k], vmax, amax)
            timed[k] = (rest.times, rest.qs, rest.vs)
    counts = {"rest_to_rest_duration_s": float(sum(durations)), "chains": len(chains),
              "chains_rest_to_rest": fallbacks}
    return timed, counts, chain_time_s


def _segments_of(pieces) -> list[list]:
    """Consecutive pieces on one transition: one segment each."""
    groups: list[list] = []
    for piece in pieces:
        if groups and groups[-1][-1].transition == piece.transition:
            groups[-1].append(piece)
        else:
            groups.append([piece])
    return groups


def _assemble(world, graph, planner, pieces, spec_path, out_path) -> tuple[Plan, dict, float]:
    """The plan of ``pieces``; with the timing counts and the chain timing's wall time."""
    vmax, amax = joint_limits(world)
    segments = []
    junctions = []
    t = 0.0
    q_start = pieces[0].qs[0] if pieces else planner.nodes[0].q
    junctions.append(Junction(t=0.0, state=planner.start_state, q=q_start))
    groups = _segments_of(pieces)
    timed_pieces, counts, chain_time_s = _timed_pieces(world, graph, planner, groups, vmax, amax)
    timed_iter = iter(timed_pieces)
    for index, group in enumerate(groups):
        transition = graph.transitions[group[0].transition]
        times, qs, vs, piece_bounds = [], [], [], []
        t_start = t
        for _piece in group:
            piece_times, piece_qs, piece_vs = next(timed_iter)
            first = len(times)
            skip = 1 if times else 0  # the junction sample of two pieces appears once
            times.extend((t + piece_times[skip:]).tolist())
            qs.extend(piece_qs[skip:])
            vs.extend(piece_vs[skip:])
            piece_bounds.append([max(first - skip, 0), len(times) - 1])
            t += float(piece_times[-1])
        segments.append(PlanSegment(
            index=index, transition=transition.name, kind=transition.kind,
            source_state=transition.source, target_state=transition.target,
            containing_state=transition.containing_state,
            t_start=t_start, t_end=t, duration_s=t - t_start,
            pieces=piece_bounds, times=times, q=np.asarray(qs), v=np.asarray(vs),
        ))
        junctions.append(Junction(t=t, state=transition.target, q=group[-1].qs[-1]))
    plan = Plan(
        spec=spec_reference(spec_path, out_path),
        graph_hash=graph.hash,
        seed=planner.seed,
        start=None if planner.start_q is None else PlanStart(state=planner.start_state, q=q_start),
        q_names=list(world.q_names),
        v_names=v_names(world.model),
        settings=world.spec.planner.model_dump(),
        limits=JointLimits(velocity=[None if not np.isfinite(x) else x for x in vmax],
                           acceleration=[None if not np.isfinite(x) else x for x in amax]),
        segments=segments,
        junctions=junctions,
        stats=PlanStats(**planner.stats.to_json()),
    )
    return plan, counts, chain_time_s
