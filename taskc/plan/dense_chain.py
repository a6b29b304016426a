"""Chains of dense pieces timed as one trajectory, their corners rounded on their leaves.

Where :mod:`taskc.plan.trajectory` cannot chain (a floating-base robot: its base is no joint
coordinate, and every whole-body piece is projected on a balance leaf), consecutive pieces between
two required stops (:func:`~taskc.plan.trajectory.must_stop`) form a *dense chain*: their points
concatenated, the knots (junction configurations) kept exactly.

Corners. At a knot ``K`` two pieces meet at an angle (TALOS: 55-176 degrees in joint space), and
along the points' path a corner is passed nearly at rest. A side of ``K`` is rounded within ``r``
of it (length in the limited coordinates, at most ``BLEND_SHARE`` of its piece): replaced by a
cubic Bezier in the tangent space at ``K`` (``x = difference(K, q)``, ``q = integrate(K, x)``)
from ``K`` (tangent ``d``) to the piece's point ``E`` at distance ``L`` (tangent ``u``, the
piece's direction there), control points ``0, +-L d / 2, E + L u / 2, E``, at most
``BLEND_STEP`` apart. As in :mod:`taskc.plan.trajectory`, free motions and transports (kinds
``other``/``loop``) take the turn and the other kinds keep their direction: ``d`` is the
direction of the side that keeps it, or the bisector when both or neither turn (both rounded);
directions are measured over a third of ``r``. Every blend point is put on its own piece's leaf
(:func:`_project_blend`: continuation, Newton error carried from the knot's to ``E``'s, then the
checker's residual test), so each piece stays on its leaf and passes through ``K``. A knot is not
rounded when its directions turn back (cosine below ``TURN_BACK``), when ``d`` would take a joint
past its limit (TALOS's plans often reach the planner's limits at a knot, a joint that stops there
whatever the shape), or when a blend point does not project.

Timing: the chain's points are one dense piece for :func:`~taskc.plan.dense_timing.dense_law`
(TOPP-RA along them, rest to rest at the chain's ends only, the points' parameter from
:func:`~taskc.plan.timing.time_parameter`); every piece is sampled by
:func:`~taskc.plan.timing._sample` over its window of the law, its knots exact, with the velocity
``s_dot T`` at the interior knots and the objects' velocities central differences over the
chain. The samples are measured against what ``taskc check`` tests (the chain slowed down
uniformly until they hold) and certified collision-free on their leaves by the planner's
validator, within the joint limits. The radii ``BLEND_RADII`` and no rounding are parameterized,
and sampled fastest first; None when none is valid.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from taskc.errors import PlanningError
from taskc.plan.dense_timing import dense_law
from taskc.plan.timing import (
    CONSISTENCY_FLOOR,
    CONSISTENCY_SHARE,
    _chords,
    _on_leaf,
    _sample,
    _tangents,
    time_parameter,
)
from taskc.plan.trajectory import (
    TURNING_KINDS,
    ChainPiece,
    _bezier,
    _limit_ratio,
    _object_velocities,
    _valid,
    must_stop,
)

#: Blend radii tried (rad, length in the limited coordinates), then none.
BLEND_RADII = (1.0, 0.3)
#: A blend takes at most this share of its piece (the two blends of one piece never overlap).
BLEND_SHARE = 0.45
#: Blend points at most this far apart (rad, limited coordinates): ``taskc check`` accepts a velocity
#: within 5 % of its limit of the positions' rate, and between two chords turning by ``a`` the
#: stored velocity departs from them by about ``a / 2`` of the speed; at this spacing a turn of 90
#: degrees over a blend of 0.15 rad is about 4 degrees per point.
BLEND_STEP = 0.01
#: A knot whose arriving and leaving directions have a cosine below this is not rounded.
TURN_BACK = -0.5
#: Blend points are projected to this share of the leaf's threshold (:func:`_project_offset`).
BLEND_TOLERANCE = 0.01
#: Slow-downs tried before a chain is given up.
MAX_SLOWDOWNS = 8


def split_dense_chains(pieces: list[ChainPiece], kinds: list[str]) -> list[list[int]]:
    """Indices of ``pieces`` in runs between required stops (segment boundaries only)."""
    chains: list[list[int]] = []
    for k, piece in enumerate(pieces):
        before = pieces[k - 1] if k else None
        if before is not None and not (before.segment != piece.segment
                                       and must_stop(kinds[before.segment], kinds[piece.segment])):
            chains[-1].append(k)
        else:
            chains.append([k])
    return chains


class _Window:
    """The part ``[t0, t1]`` of a chain's law as the profile of one piece (times from ``t0``)."""

    def __init__(self, law, t0: float, t1: float):
        self.law, self.t0, self.duration = law, t0, t1 - t0

    def at(self, t: float) -> tuple[float, float]:
        return self.law.at(self.t0 + t)

    @staticmethod
    def switch_times() -> list[float]:
        return []


def _lengths(model, qs, limited) -> np.ndarray:
    """Cumulative length of the polyline ``qs`` in the limited coordinates, from its first point."""
    steps = [float(np.linalg.norm(pin.difference(model, a, b)[limited])) for a, b in zip(qs[:-1], qs[1:],
                                                                                        strict=True)]
    return np.concatenate([[0.0], np.cumsum(steps)])


def _unit(x: np.ndarray) -> np.ndarray | None:
    norm = float(np.linalg.norm(x))
    return None if norm < 1e-9 else x / norm


class _Side:
    """One side of a knot: the piece's points from the knot outwards, their lengths from it."""

    def __init__(self, model, piece: ChainPiece, incoming: bool, limited, share_of: float):
        self.piece, self.incoming = piece, incoming
        self.points = list(reversed(piece.qs)) if incoming else list(piece.qs)  # from the knot
        self.lengths = _lengths(model, self.points, limited)
        self.room = share_of * self.lengths[-1]

    def index_at(self, distance: float) -> int:
        """The first point at least ``distance`` from the knot (not past the piece's other end)."""
        return int(min(np.searchsorted(self.lengths, distance), len(self.points) - 1))


def _newton_error(leaf, q) -> np.ndarray:
    """The stacked error of the constraints Newton solves on ``leaf`` at ``q``."""
    return leaf._stack(q)[1] if leaf._newton_items else np.zeros(0)


def _project_offset(leaf, q: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``q`` moved (robots only, objects following) until the leaf's Newton error equals ``target``
    (damped least squares as :meth:`~taskc.plan.path.Leaf.project`, joint limits clamped), or as
    close as ``max_iterations`` steps get it."""
    model = leaf.model
    q = leaf.follow(np.array(q, dtype=float))
    for _ in range(leaf.max_iterations):
        _, e, J = leaf._stack(q)
        r = e - target
        if float(np.linalg.norm(r)) < BLEND_TOLERANCE * leaf.threshold:
            return q
        Jr = J.take(leaf._robot_v_index, axis=1)
        A = Jr @ Jr.T
        A.flat[::A.shape[0] + 1] += 1e-6
        dv = np.zeros(model.nv)
        dv[leaf._robot_v_index] = -Jr.T @ np.linalg.solve(A, r)
        q = pin.integrate(model, q, dv)
        q[leaf._limited_q_index] = np.clip(q[leaf._limited_q_index], leaf._lower, leaf._upper)
        q = leaf.follow(q)
    return q  # as close as Newton got: the caller's residual test decides


def _project_blend(model, leaf, knot, end, xs) -> list[np.ndarray]:
    """The points ``integrate(knot, x)`` put on ``leaf``. Newton leaves every point of a piece with
    an error below the threshold but not zero, and the projected error of the knot is not that of
    the blend's other end ``end``; a blend point projected to zero error (or only once its error
    passes the threshold) jumps by Newton's whole correction (a joint by 3 mrad for a 1e-4 error on
    TALOS), a kink. So the error is carried from the knot's to the end's, linearly in the point's
    index (:func:`_project_offset`); by continuation, each from the last one projected."""
    if not leaf.needs_projection:
        return [leaf.follow(pin.integrate(model, knot, x)) for x in xs]
    e_knot, e_end = _newton_error(leaf, knot), _newton_error(leaf, end)
    out, previous, x_previous = [], knot, np.zeros_like(xs[0])
    for k, x in enumerate(xs, start=1):
        share = k / (len(xs) + 1)
        q = _project_offset(leaf, pin.integrate(model, previous, x - x_previous),
                            (1.0 - share) * e_knot + share * e_end)
        out.append(_on_leaf(leaf, q, 0.0))
        previous, x_previous = out[-1], x
    return out


def _within(leaf, q: np.ndarray) -> bool:
    """``q`` within the joint limits the planner projects to (the leaf's, with their margin)."""
    x = q[leaf._limited_q_index]
    return bool(np.all(x >= leaf._lower) and np.all(x <= leaf._upper))


def _knot_blend(world, before: ChainPiece, after: ChainPiece, radius: float, limited):
    """(points replacing the end of ``before``, points replacing the start of ``after``) around
    their knot, or None (module docstring)."""
    model = world.model
    sides = (_Side(model, before, True, limited, BLEND_SHARE), _Side(model, after, False, limited, BLEND_SHARE))
    turns = [side.piece.kind in TURNING_KINDS for side in sides]
    blended = turns if turns[0] != turns[1] else [True, True]
    radii = [min(radius, side.room) if blend else 0.0 for side, blend in zip(sides, blended, strict=True)]
    if max(radii) <= 1e-6 or any(len(side.points) < 3 for side in sides):
        return None
    knot = before.qs[-1]

    def log(q):
        return pin.difference(model, knot, q)

    away = []  # unit directions leaving the knot along each side (measured over a third of a radius)
    for side in sides:
        u = _unit(log(side.points[max(side.index_at(min(max(radii), side.room) / 3.0), 1)]))
        if u is None:
            return None
        away.append(u)
    if float(-away[0] @ away[1]) < TURN_BACK:
        return None
    if blended[0] != blended[1]:  # the side that does not turn keeps its direction
        d = away[1] if blended[0] else -away[0]
    else:  # the bisector of arriving (-away[0]) and leaving (away[1])
        d = _unit(away[1] - away[0])
        if d is None:
            return None
    if not all(_within(before.leaf, pin.integrate(model, knot, step * d)) for step in (-1e-3, 1e-3)):
        return None  # a joint at its limit at the knot: it stops there whatever the path's shape
    out = []
    for side, sign, r in zip(sides, (-1.0, 1.0), radii, strict=True):
        if r <= 0.0:
            out.append(list(side.piece.qs))
            continue
        i = side.index_at(r)
        end = log(side.points[i])
        length = float(np.linalg.norm(end[limited]))
        inwards = _unit(log(side.points[i - 1]) - end)  # the piece's direction at E, to the knot
        if i == 0 or inwards is None or length <= 1e-9:
            return None
        # from the knot (tangent d outwards on this side) to E: reversed for the incoming side
        xs = _bezier(np.zeros_like(end), sign * 0.5 * length * d, end + 0.5 * length * inwards, end,
                     max(4, math.ceil(1.5 * length / BLEND_STEP)))
        qs = _project_blend(model, side.piece.leaf, knot, side.points[i], xs)
        points = [knot, *qs, *side.points[i:]]  # from the knot outwards
        out.append(list(reversed(points)) if side.incoming else points)
    return out[0], out[1]


def chain_points(world, chain: list[ChainPiece], radius: float | None, limited) -> list[list[np.ndarray]]:
    """Per piece, its points with the knots of the chain rounded by ``radius`` (None: unchanged)."""
    points = [list(piece.qs) for piece in chain]
    if radius is None:
        return points
    for k in range(len(chain) - 1):
        before = ChainPiece(chain[k].segment, chain[k].kind, chain[k].leaf, points[k])
        try:
            blend = _knot_blend(world, before, chain[k + 1], radius, limited)
        except PlanningError:  # a blend point that does not return on its leaf
            blend = None
        if blend is not None:
            points[k], points[k + 1] = blend
    return points


def _law(world, points: list[list[np.ndarray]], vmax, amax):
    """(chain points, parameter, tangents, index of each piece's last point, TOPP-RA law) or None."""
    model = world.model
    qs = list(points[0])
    ends = [len(qs) - 1]
    for piece in points[1:]:
        qs.extend(piece[1:])
        ends.append(len(qs) - 1)
    ss = time_parameter(model, qs, np.linspace(0.0, 1.0, len(qs)), vmax)
    chords = _chords(model, qs, ss)
    tangents = _tangents(model, qs, ss, chords)
    law = dense_law(ss, chords, tangents, vmax, amax, CONSISTENCY_SHARE * vmax + CONSISTENCY_FLOOR)
    return None if law is None else (qs, ss, tangents, ends, law)


def _knot_times(law, ss, ends) -> list[float]:
    """Unscaled times of the chain's start and of each piece's last point (gridpoints of the law)."""
    index = np.searchsorted(law.ss, [ss[0]] + [ss[e] for e in ends])
    return [float(law.ts[i]) for i in index]


def _sample_chain(world, chain, found, scale: float, max_dt: float):
    qs, ss, tangents, ends, law = found
    law = law.stretched(scale)
    times = [scale * t for t in _knot_times(law, ss, ends)]
    starts = [0] + ends[:-1]
    timed = []
    for k, piece in enumerate(chain):
        a, b = starts[k], ends[k]
        window = _Window(law, times[k], times[k + 1])
        sampled = _sample(world, piece.leaf, qs[a:b + 1], ss[a:b + 1], tangents[a:b + 1], window, max_dt)
        for i, t in ((0, times[k]), (-1, times[k + 1])):  # the knots pass at s_dot T (zero at the ends)
            sampled.vs[i] = law.at(t)[1] * tangents[a if i == 0 else b]
        timed.append((sampled.times, sampled.qs, sampled.vs))
    timed[0][2][0] = 0.0
    timed[-1][2][-1] = 0.0
    _object_velocities(world, timed)
    return timed


def time_dense_chain(world, chain: list[ChainPiece], vmax, amax, validator, max_dt: float = 0.01):
    """Time ``chain`` as one trajectory (module docstring); per piece (times from the piece's
    start, qs, vs), or None when no shape gives a valid trajectory."""
    limited = np.isfinite(vmax)
    candidates = []
    for order, radius in enumerate((*BLEND_RADII, None)):
        found = _law(world, chain_points(world, chain, radius, limited), vmax, amax)
        if found is not None:
            candidates.append((found[-1].duration, order, found))
    for _, _, found in sorted(candidates, key=lambda c: c[:2]):
        scale = 1.0
        try:
            for _attempt in range(MAX_SLOWDOWNS):
                timed = _sample_chain(world, chain, found, scale, max_dt)
                ratio = _limit_ratio(world, timed, vmax, amax)
                if ratio <= 1.0 + 1e-9:
                    break
                scale *= ratio * 1.001
        except PlanningError:
            continue
        if ratio <= 1.0 + 1e-9 and _valid(world, chain, timed, validator):
            return [(times - times[0], qs, vs) for times, qs, vs in timed]
    return None
