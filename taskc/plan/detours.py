"""Removing useless manipulation cycles from a path, before the shortcut.

A path found by the Manipulation RRT may go through other states and come back: the object
put down and lifted again without letting go (same grasp, so same transport leaf), released
and grasped again the same way, a free motion wandering to a pregrasp and back. Such a
*detour* between two configurations ``q_i`` (start of piece ``i``) and ``q_j`` (end of piece
``j - 1``) is removed when one transition of the graph joins them under the planner's
connection rule: from the state ``q_i`` was reached in to the state ``q_j`` was reached in,
both on the transition's leaf (same object placements / same grasps, bit for bit as
:meth:`~taskc.plan.path.Leaf.follow` keeps them), and a path on that leaf between them is
valid (projected where the leaf needs it, continuous, collision-free under the planner's
continuous validator). Tried in that order:

1. the straight piece ``q_i -> q_j`` (projected on the leaf);
2. two straight pieces through a *via* configuration on the same leaf: first the detour's
   own configurations that lie on it (e.g. the lifted configuration before a put, the one
   after the lift that undoes it), then the midpoint of ``q_i``, ``q_j`` moved by a random
   offset in the robots' joints (``VIA_TRIES`` draws of the planner's generator, growing
   spread), projected on the leaf.

Jumps are tried longest first from each ``i`` (the whole rest of the path first), so a
cycle repeated twelve times goes at once. No waypoint is skipped: the join is a transition
of the graph between the two states, so a vertical lift or an approach is never cut.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from taskc.plan.mrrt import Piece
from taskc.plan.path import interpolate

#: Random via configurations tried per detour when no straight join and no own via works.
VIA_TRIES = 6
#: Spread of the random via offsets (rad per robot joint), the first try's; doubled each try.
VIA_SPREAD = 0.1


def straight_piece(planner, transition, leaf, qa, qb) -> Piece | None:
    """The straight piece ``qa -> qb`` on ``leaf`` of ``transition`` when it is continuous and
    collision-free."""
    path = interpolate(leaf, qa, qb, planner.validator.step, planner.metric)
    if not path.ok:
        return None
    planner.validator.use_leaf(leaf.grasped)
    if planner.validator.path_collision(path.qs, leaf.follow):
        return None
    return Piece(transition.name, path.qs, path.s)


def _state_before(planner, pieces: list[Piece], i: int) -> str:
    """The state the configuration at the start of piece ``i`` was reached in."""
    return planner.start_state if i == 0 else planner.graph.transitions[pieces[i - 1].transition].target


def _joining_transitions(planner, qa, state_a: str, qb, state_b: str):
    """Transitions from ``state_a`` to ``state_b`` whose leaf holds both ``qa`` and ``qb``, with
    that leaf."""
    if planner._residual(state_b, qb) >= planner.threshold:
        return
    for transition in planner.graph.transitions_from(state_a):
        if transition.target != state_b or not planner._leaf_equal(transition, qa, qb):
            continue
        leaf = planner._leaf(transition, qa)
        if leaf.holds(qb):
            yield transition, leaf


def _via_candidates(planner, leaf, qa, qb, inner: list[np.ndarray]):
    """Via configurations on ``leaf``: the detour's own (``inner``), then random ones."""
    for q in inner:
        if leaf.holds(q):
            yield q
    robot = planner.context.robot_v_index
    middle = pin.interpolate(planner.world.model, qa, qb, 0.5)
    spread = VIA_SPREAD
    for _ in range(VIA_TRIES):
        offset = np.zeros(planner.world.model.nv)
        offset[robot] = planner.rng.normal(scale=spread, size=len(robot))
        q, ok = leaf.project(pin.integrate(planner.world.model, middle, offset))
        spread *= 2.0
        if ok and planner.world.within_limits(q) and leaf.holds(q):
            yield q


def _join(planner, qa, state_a, qb, state_b, inner) -> list[Piece] | None:
    """A valid path of one or two straight pieces ``qa -> qb`` on a transition from ``state_a``
    to ``state_b``, if one is found."""
    joins = list(_joining_transitions(planner, qa, state_a, qb, state_b))
    for transition, leaf in joins:
        piece = straight_piece(planner, transition, leaf, qa, qb)
        if piece is not None:
            return [piece]
    for transition, leaf in joins:
        for via in _via_candidates(planner, leaf, qa, qb, inner):
            first = straight_piece(planner, transition, leaf, qa, via)
            second = first and straight_piece(planner, transition, leaf, via, qb)
            if second:
                return [first, second]
    return None


def remove_detours(planner, pieces: list[Piece]) -> tuple[list[Piece], int]:
    """Replace pieces ``i..j-1`` by a direct join when one is valid (module docstring), longest
    jumps first; returns (pieces, number of detours removed)."""
    graph = planner.graph
    pieces = list(pieces)
    removed = 0
    i = 0
    while i < len(pieces) - 1:
        state_i, qa = _state_before(planner, pieces, i), pieces[i].qs[0]
        for j in range(len(pieces), i + 1, -1):
            state_j = graph.transitions[pieces[j - 1].transition].target
            # via points are only worth their cost across a real manipulation detour
            kinds = {graph.transitions[p.transition].kind for p in pieces[i:j]}
            inner = [p.qs[-1] for p in pieces[i:j - 1]] if kinds - {"other", "loop"} else None
            if inner is None:
                joined = _join_straight(planner, qa, state_i, pieces[j - 1].qs[-1], state_j)
            else:
                joined = _join(planner, qa, state_i, pieces[j - 1].qs[-1], state_j, inner)
            if joined is not None:
                pieces[i:j] = joined
                removed += 1
                break
        i += 1
    return pieces, removed


def _join_straight(planner, qa, state_a, qb, state_b) -> list[Piece] | None:
    for transition, leaf in _joining_transitions(planner, qa, state_a, qb, state_b):
        piece = straight_piece(planner, transition, leaf, qa, qb)
        if piece is not None:
            return [piece]
    return None
