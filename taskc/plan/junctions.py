"""Junction configurations re-chosen on the branch of their contact neighbour, before the shortcut.

A *contact* piece is the short gripper motion near an object: an approach (``grasp``), a
retreat (``release``), a ``lift`` or a ``put``. Its two end configurations are *junctions*
(waypoint configurations where the path changes transition) and the Manipulation RRT makes them
independently: the two ends of a connection between trees come from two trees, each end
projected from its own random guess, and the detour pass may join a pregrasp to a grasp through
a via. On a 7-joint arm the two ends of a contact piece can then lie on different
inverse-kinematics branches: a few centimetres of gripper motion become 2-3 rad of joint travel
per arm, with joints at the planner's margin (a hand-change approach without any leaf constraint
swings the held box through the air). HPP projects a waypoint from its neighbour instead.

This pass does that after the search, for every junction ``J`` between a run of pieces on one
transition ``A`` (ending at ``J``) and a run on another transition ``B`` (starting at ``J``),
where one of the two runs is a contact run with far end ``F`` (``A``'s start, or ``B``'s end):

1. ``J'`` = Newton projection of ``F`` (damped least squares on the robots' joints, joint limits
   clamped to the planner's, with its margin: :meth:`~taskc.plan.path.Leaf.project`) on the
   constraints of the states ``J`` lies in (``A``'s target, ``B``'s source), ``A``'s leaf
   constraints with the right-hand side of ``A``'s leaf and ``B``'s with the right-hand side at
   ``J``; the objects follow ``A``'s leaf (at rest in the world, or fixed in their gripper). The
   rows Newton solves go to the planner's target tolerance (a quarter of ``error_threshold``), as
   the search's own waypoints. Newton moves the joints from ``F`` by least-squares corrections,
   so ``J'`` lies on ``F``'s branch, a few centimetres of gripper motion away.
2. The contact run becomes one straight piece ``F -> J'`` on its leaf; the other side's piece
   next to ``J`` becomes one straight piece between its other end and ``J'``, or, when that is
   not valid, its old piece followed by a straight piece between ``J`` and ``J'`` (the swing moves
   out of the contact piece into the free motion, whose old path stays as it was). Valid means:
   ``J'`` within the planner's joint limits and below the threshold on its states, ``B``'s leaf
   through ``J'`` the same as through ``J`` (same leaf parameters) and holding ``B``'s far end,
   every new piece continuous and collision-free under the planner's continuous validator, objects
   on their leaf (:func:`~taskc.plan.detours.straight_piece`).
3. It is kept when the contact run's joint travel (sum of the Euclidean norms of the robot-joint
   steps between stored points, as ``arm_path_length_rad``) drops by more than :data:`MIN_GAIN`
   and the other side, when it is a contact piece too, does not get longer: a junction already on
   its neighbour's branch is left as it is (its re-projection only moves it within the arm's
   redundancy, by at most 0.14 rad on the box flip's seeds 0-39).

Junctions are visited in path order; where both runs are contact runs (the grasp configuration
between an approach and a lift or a retreat), ``J`` is re-projected from each far end and the
larger valid gain is kept. No random draw: deterministic. The plan's first and last
configurations are not junctions and never move.
"""

from __future__ import annotations

import numpy as np

from taskc.plan.detours import straight_piece
from taskc.plan.mrrt import TARGET_TOLERANCE, Piece

#: Transition kinds whose piece is a short gripper motion at an object.
CONTACT_KINDS = ("grasp", "release", "lift", "put")
#: A new junction is kept only when its contact run's joint travel drops by more (rad). On the box
#: flip's seeds 0-39 the re-projection gains either at most 0.14 rad (the arm's redundancy: the
#: junction is on its neighbour's branch already) or at least 1.07 rad (another branch).
MIN_GAIN = 0.5


def joint_travel(planner, pieces: list[Piece]) -> float:
    """Sum over ``pieces`` of the Euclidean norms of the robot-joint steps between stored points."""
    mask = planner.robot_q_mask
    return float(sum(np.linalg.norm((b - a)[mask]) for piece in pieces
                     for a, b in zip(piece.qs[:-1], piece.qs[1:], strict=False)))


def _runs(planner, pieces: list[Piece]) -> list[tuple[int, int]]:
    """``[(first, last + 1)]`` of the runs of consecutive pieces on one transition and one leaf."""
    runs: list[tuple[int, int]] = []
    for k, piece in enumerate(pieces):
        if runs and pieces[runs[-1][0]].transition == piece.transition and planner._leaf_equal(
                planner.graph.transitions[piece.transition], pieces[runs[-1][0]].qs[0], piece.qs[0]):
            runs[-1] = (runs[-1][0], k + 1)
        else:
            runs.append((k, k + 1))
    return runs


def _project(planner, before: Piece, after: Piece, guess: np.ndarray) -> np.ndarray | None:
    """``guess`` projected on the junction of ``before`` (ending there) and ``after`` (starting
    there): the junction's state, ``before``'s leaf and ``after``'s leaf through the junction."""
    graph = planner.graph
    a, b = graph.transitions[before.transition], graph.transitions[after.transition]
    # the junction lies in both states (the search may reach a configuration in one and find it in
    # the other: the last waypoint of a chain already in the chain's final state)
    states = [a.target] if b.source == a.target else [a.target, b.source]
    constraints = [(c, None) for c in dict.fromkeys(c for s in states for c in graph.states[s].constraints)]
    constraints += a.split_leaf(planner._leaf_params(a, before.qs[0]))
    constraints += b.split_leaf(planner._leaf_params(b, after.qs[0]))
    target = planner._leaf(a, before.qs[0], constraints)
    target.newton_tolerance = TARGET_TOLERANCE * planner.threshold
    q, ok = target.project(guess)
    if not ok or any(planner._residual(s, q) >= planner.threshold for s in states):
        return None
    limited = planner.context.limited_q_index
    if np.any(q[limited] < planner.context.lower) or np.any(q[limited] > planner.context.upper):
        return None
    return q


def _rejoined(planner, before: Piece, after: Piece, q: np.ndarray, contact_left: bool):
    """``(pieces ending at q, pieces starting at q)`` replacing ``before`` and ``after`` once their
    junction moves to ``q``, when valid; None otherwise (``after``'s leaf must be the same through
    ``q``). The contact side is one straight piece on its leaf; the other side is one straight
    piece from its other end, or else goes through the old junction (its old piece, then a straight
    piece between the old junction and ``q``)."""
    graph = planner.graph
    a, b = graph.transitions[before.transition], graph.transitions[after.transition]
    leaf_a = planner._leaf(a, before.qs[0])
    if not leaf_a.holds(q) or not planner._leaf_equal(b, after.qs[0], q):
        return None
    leaf_b = planner._leaf(b, q)
    if not leaf_b.holds(after.qs[-1]):
        return None
    old = after.qs[0]
    if contact_left:
        first = _valid(straight_piece(planner, a, leaf_a, before.qs[0], q))
        second = first and (_valid(straight_piece(planner, b, leaf_b, q, after.qs[-1]))
                            or _valid(straight_piece(planner, b, leaf_b, q, old), after))
    else:
        second = _valid(straight_piece(planner, b, leaf_b, q, after.qs[-1]))
        first = second and (_valid(straight_piece(planner, a, leaf_a, before.qs[0], q))
                            or _valid(before, straight_piece(planner, a, leaf_a, old, q)))
    return (first, second) if first and second else None


def _valid(*pieces: Piece | None) -> list[Piece] | None:
    """``pieces`` as a list when none of them is None."""
    return None if any(p is None for p in pieces) else list(pieces)


def _candidate(planner, pieces, left: tuple[int, int], right: tuple[int, int], contact_left: bool):
    """``(lo, hi, new pieces, gain)``: ``pieces[lo:hi]`` replaced with their junction re-projected
    from the far end of the contact run (``left`` if ``contact_left``, else ``right``), the gain
    being the contact run's drop in joint travel; or None."""
    # the contact run becomes one piece; the other side changes only its piece next to the junction
    lo, hi = (left[0], right[0] + 1) if contact_left else (left[1] - 1, right[1])
    before, after = _span(pieces, lo, left[1]), _span(pieces, right[0], hi)
    q = _project(planner, before, after, before.qs[0] if contact_left else after.qs[-1])
    new = None if q is None else _rejoined(planner, before, after, q, contact_left)
    if new is None:
        return None
    old = (pieces[lo:left[1]], pieces[right[0]:hi])
    contact, other = (0, 1) if contact_left else (1, 0)
    gain = joint_travel(planner, old[contact]) - joint_travel(planner, new[contact])
    other_kind = planner.graph.transitions[new[other][0].transition].kind
    if other_kind in CONTACT_KINDS and joint_travel(planner, new[other]) > joint_travel(planner, old[other]):
        return None
    return (lo, hi, [*new[0], *new[1]], gain) if gain > MIN_GAIN else None


def _span(pieces: list[Piece], lo: int, hi: int) -> Piece:
    """``pieces[lo:hi]`` (one transition, one leaf) as a piece from its first to its last
    configuration (only its ends and transition are read)."""
    return pieces[lo] if hi == lo + 1 else Piece(pieces[lo].transition, [pieces[lo].qs[0], pieces[hi - 1].qs[-1]],
                                                  [0.0, 1.0])


def rechoose_junctions(planner, pieces: list[Piece]) -> tuple[list[Piece], int]:
    """Every junction next to a contact run re-projected from the run's far end when that is
    valid and shortens the joint travel (module docstring); returns (pieces, junctions moved)."""
    pieces = list(pieces)
    moved = 0
    k = 0
    while True:
        runs = _runs(planner, pieces)
        if k >= len(runs) - 1:
            return pieces, moved
        left, right = runs[k], runs[k + 1]
        if pieces[left[0]].transition == pieces[right[0]].transition:
            k += 1
            continue
        kinds = [planner.graph.transitions[pieces[r[0]].transition].kind for r in (left, right)]
        options = [_candidate(planner, pieces, left, right, side == 0)
                   for side in (0, 1) if kinds[side] in CONTACT_KINDS]
        options = [o for o in options if o is not None]
        if options:
            lo, hi, new, _gain = max(options, key=lambda o: o[3])
            pieces[lo:hi] = new
            moved += 1
        k += 1
