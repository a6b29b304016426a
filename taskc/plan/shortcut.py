"""Random shortcut that never leaves a leaf.

Only consecutive pieces on the *same transition and leaf* may be merged: a shortcut
between two points of such a run is the projected straight path on that leaf
(collision-checked like any planner path). Pieces on different transitions are
never cut across, so waypoints (pregrasp, grasp-placement, preplacement: the
vertical lift) and every transition's constraints survive, unlike a shortcut over
the whole configuration space.

Because every extension of :mod:`taskc.plan.mrrt` is one straight projected
piece, runs are usually one piece long and that shortcut has little to cut.

:func:`skip_detours` first removes detours between two configurations of the
path that one transition can join directly, under the planner's connection rule
(the later configuration must have been reached in that transition's target
state, both on its leaf): a useless place-and-regrasp (transport to C, put,
release, grasp again, lift) becomes one transport, a free-motion detour one
straight motion. It never skips a waypoint either.
"""

from __future__ import annotations

from taskc.plan.mrrt import Piece
from taskc.plan.path import interpolate


def _straight_piece(planner, transition, leaf, qa, qb) -> Piece | None:
    """The straight piece ``qa -> qb`` on ``leaf`` of ``transition`` when it is continuous and
    collision-free."""
    path = interpolate(leaf, qa, qb, planner.validator.step, planner.metric)
    if not path.ok:
        return None
    planner.validator.use_leaf(leaf.grasped)
    if planner.validator.path_collision(path.qs, leaf.follow):
        return None
    return Piece(transition.name, path.qs, path.s)


def _direct(planner, qa, state_a: str, qb, state_b: str) -> Piece | None:
    """A valid straight piece ``qa -> qb`` on a transition from ``state_a`` to ``state_b``, if
    any."""
    graph, threshold = planner.graph, planner.threshold
    if planner._residual(state_b, qb) >= threshold:
        return None
    for transition in graph.transitions_from(state_a):
        if transition.target != state_b or not planner._leaf_equal(transition, qa, qb):
            continue
        leaf = planner._leaf(transition, qa)
        if not leaf.holds(qb):
            continue
        piece = _straight_piece(planner, transition, leaf, qa, qb)
        if piece is not None:
            return piece
    return None


def skip_detours(planner, pieces: list[Piece]) -> tuple[list[Piece], int]:
    """Replace pieces ``i..j-1`` by one direct piece when valid (longest jumps first); returns
    (pieces, skips)."""
    graph = planner.graph
    pieces = list(pieces)
    skips = 0
    i = 0
    while i < len(pieces) - 1:
        state_i = planner.start_state if i == 0 else \
            graph.transitions[pieces[i - 1].transition].target
        qa = pieces[i].qs[0]
        for j in range(len(pieces), i + 1, -1):
            state_j = graph.transitions[pieces[j - 1].transition].target
            direct = _direct(planner, qa, state_i, pieces[j - 1].qs[-1], state_j)
            if direct is not None:
                pieces[i:j] = [direct]
                skips += 1
                break
        i += 1
    return pieces, skips


def shortcut(planner, pieces: list[Piece], iterations: int) -> tuple[list[Piece], int]:
    """Skip detours, then merge runs of pieces on one transition when the direct path is valid.

    Returns (pieces, number of skips and merges).
    """
    rng = planner.rng
    pieces, merges = skip_detours(planner, pieces)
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
            piece = _straight_piece(planner, transition, leaf, qa, qb) if leaf.holds(qb) else None
            if piece is None:
                continue
            run[i:j] = [piece]
            merges += 1
        out.extend(run)
    return out, merges
