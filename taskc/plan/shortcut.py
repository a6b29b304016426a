"""Random shortcut that never leaves a leaf.

Only consecutive pieces on the *same transition and leaf* may be merged: a shortcut
between two points of such a run is the projected straight path on that leaf
(collision-checked like any planner path). Pieces on different transitions are
never cut across, so waypoints (pregrasp, grasp-placement, preplacement: the
vertical lift) and every transition's constraints survive, unlike a shortcut over
the whole configuration space.

Because every extension of :mod:`taskc.plan.mrrt` is one straight projected
piece, runs are usually one piece long and the shortcut has nothing to cut; the
planner's paths are short because their waypoint configurations are generated
near the previous one.
"""

from __future__ import annotations

from taskc.plan.mrrt import Piece
from taskc.plan.path import interpolate


def shortcut(planner, pieces: list[Piece], iterations: int) -> tuple[list[Piece], int]:
    """Merge runs of pieces on one transition when the direct path is valid; returns (pieces, merges)."""
    rng = planner.rng
    out: list[Piece] = []
    merges = 0
    runs: list[list[Piece]] = []
    for piece in pieces:
        if runs and runs[-1][-1].transition == piece.transition and \
                planner._leaf_equal(planner.graph.transitions[piece.transition], runs[-1][0].qs[0], piece.qs[0]):
            runs[-1].append(piece)
        else:
            runs.append([piece])
    budget = iterations
    for run in runs:
        while len(run) > 1 and budget > 0:
            budget -= 1
            i, j = sorted(int(x) for x in rng.choice(len(run) + 1, size=2, replace=False))
            if j - i < 2:
                continue
            transition = planner.graph.transitions[run[i].transition]
            qa, qb = run[i].qs[0], run[j - 1].qs[-1]
            leaf = planner._leaf(transition, qa)
            path = interpolate(leaf, qa, qb, planner.validator.step, planner.metric)
            if not path.ok:
                continue
            planner.validator.use_leaf(leaf.grasped)
            if planner.validator.path_collision(path.qs, leaf.follow):
                continue
            run[i:j] = [Piece(run[i].transition, path.qs, path.s)]
            merges += 1
        out.extend(run)
    return out, merges
