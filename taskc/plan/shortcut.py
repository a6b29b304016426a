"""Random shortcut that never leaves a leaf.

Only consecutive pieces on the *same transition and leaf* may be merged: a shortcut
between two points of such a run is the projected straight path on that leaf
(collision-checked like any planner path). Pieces on different transitions are
never cut across, so waypoints (pregrasp, grasp-placement, preplacement: the
vertical lift) and every transition's constraints survive, unlike a shortcut over
the whole configuration space.

Because every extension of :mod:`taskc.plan.mrrt` is one straight projected
piece, runs are usually one piece long and that shortcut has little to cut.
Detours through other states are removed before, by :mod:`taskc.plan.detours`.
"""

from __future__ import annotations

from taskc.plan.detours import straight_piece
from taskc.plan.mrrt import Piece


def shortcut(planner, pieces: list[Piece], iterations: int) -> tuple[list[Piece], int]:
    """Merge runs of pieces on one transition when the direct path is valid.

    Returns (pieces, number of merges).
    """
    rng = planner.rng
    merges = 0
    out: list[Piece] = []
    runs: list[list[Piece]] = []
    for piece in pieces:
        transition = planner.graph.transitions[piece.transition]
        if runs and runs[-1][-1].transition == piece.transition and \
                planner._leaf_equal(transition, runs[-1][0].qs[0], piece.qs[0]):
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
            piece = straight_piece(planner, transition, leaf, qa, qb) if leaf.holds(qb) else None
            if piece is None:
                continue
            run[i:j] = [piece]
            merges += 1
        out.extend(run)
    return out, merges
