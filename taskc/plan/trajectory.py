"""Timing across pieces: consecutive segments timed as one trajectory, stopping only where needed.

A *chain* is a run of consecutive pieces (of one or several segments) joined by knots where the
motion need not stop. The robot must be at rest (:func:`must_stop`) after a ``grasp`` (the
gripper closes) and a ``put`` (contact made), before a ``release`` (the gripper opens) and a
``lift`` (contact broken), and at the plan's two ends. Every other knot is passed at speed.

Geometry (robot joint coordinates ``x``, one per active robot joint; objects follow each
segment's leaf). A piecewise-linear path can only be followed through a corner at rest, so
the path is made C1 at every knot of a chain while still passing through it (junctions stay
in their states). At knot ``K`` with incoming unit direction ``u_in`` and outgoing ``u_out``
a common tangent ``d`` is chosen: pieces that are straight and on leaves that need no
projection are *free* (their shape may change); free motions and transports (kinds
``other``/``loop``) *turn*, approaches, retreats, lifts and puts keep their direction. ``d``
is the direction of the neighbour that keeps it, or the bisector ``(u_in + u_out)/|.|`` when
both or neither of two free neighbours turn. Each free piece ``a -> b`` (length ``L``, unit
``u``) is then replaced, for the blend radius ``inf`` (``BLEND_RADII``), by one cubic
Bezier over its whole length, control points ``a, a + LEG L t_a, b - LEG L t_b, b`` (``t_a``,
``t_b`` the knot tangents, ``u`` at a chain end), the turn spread over the piece; for the
other radii ``r`` by the straight line with its ends within ``min(r, BLEND_SHARE L)`` of a knot
replaced by Bezier blends from ``E = K -/+ r u`` (tangent ``u``) to ``K`` (tangent ``d``),
control points ``E, E + r u / 2, K - r d / 2, K``. A projected piece (lift/put with a guide,
closed chains) keeps its points. A knot where neither side is free, or where two free pieces
meet turning back (``u_in . u_out < -0.5``, no bisector), splits the chain there (rest).

Timing: a cubic spline through the dense chain points, parameterized by chord length ``s``
(collinear points give exactly the line), timed by TOPP-RA (toppra, ``seidel`` solver,
``ParametrizeConstAccel``'s law: constant ``s_ddot`` between gridpoints) under the joint
velocity and acceleration limits, from rest to rest. Every knot is a gridpoint, so its time is
exact and its sample is the stored knot itself. Samples at most ``max_dt`` apart; a sample of a
projected leaf is projected back on it (:func:`~taskc.plan.timing._on_leaf`); objects follow
their leaf; their velocities are central differences. Limits are then measured on the samples
(velocities, finite-difference accelerations, position/velocity consistency, what ``taskc
check`` tests) and the chain is slowed uniformly (time scale ``k``: velocities ``/k``,
accelerations ``/k^2``) until they hold.

Validity: the timed samples (the polyline ``taskc check`` verifies) of each segment are
certified collision-free by the planner's continuous validator on the segment's leaf, within
joint limits and on the leaf. Every blend radius is parameterized; they are tried in the order of
their TOPP-RA durations (the fastest first), and a chain none of them gives a valid trajectory
is left to :func:`~taskc.plan.timing.time_piece` (rest to rest per piece).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from taskc.errors import PlanningError
from taskc.plan.dense_timing import ConstAccelLaw, rest_to_rest_law
from taskc.plan.timing import _on_leaf, consistency_ratios

#: Kinds of segment after which / before which the robot must be at rest.
STOP_AFTER = frozenset({"grasp", "put"})
STOP_BEFORE = frozenset({"release", "lift"})
#: Kinds of segment whose pieces take the blends when they can.
TURNING_KINDS = frozenset({"other", "loop"})
#: Blend radii tried in turn (rad, in robot joint space), then rest to rest.
BLEND_RADII = (math.inf, 0.3, 0.1)  # inf: one Bezier over the whole piece
#: A blend takes at most this share of its piece (two blends of one piece never overlap).
BLEND_SHARE = 0.45
#: Leg of the whole-piece Bezier, as a share of the piece length.
LEG = 1 / 4
#: Gridpoints of TOPP-RA at most this far apart in ``s`` (rad): its constraints hold at the
#: gridpoints only. The shapes are ranked on the coarse grid; a chain whose samples then exceed
#: a limit is parameterized again on the fine one before being slowed down (at 0.02 the samples
#: of a handover chain overshot the acceleration limit by 23 %: slowed down by 11 %, it lost to
#: rest to rest).
GRID_STEP, FINE_GRID_STEP = 0.02, 0.005
#: TOPP-RA is given the limits times this. Its constraints hold at gridpoints only, and the samples
#: are measured and the chain slowed down where they exceed a limit; at 0.99 a velocity-bound transit
#: lost its 1 % and chains with a sharp corner lost to rest to rest by less than that (issue 13:
#: 0.3-0.4 points of reduction on panda, hpp and handover seeds).
LIMIT_MARGIN = 1.0
#: Points of a straight piece at most this far apart (rad) and per Bezier blend.
LINE_STEP, BLEND_POINTS = 0.02, 12


def must_stop(kind_before: str, kind_after: str) -> bool:
    """True when the robot must be at rest between a segment of ``kind_before`` and one of
    ``kind_after`` (a gripper action or a contact change)."""
    return kind_before in STOP_AFTER or kind_after in STOP_BEFORE


@dataclass
class ChainPiece:
    """One planner piece inside a chain: its segment, leaf and stored points (world layout)."""

    segment: int
    kind: str
    leaf: object
    qs: list[np.ndarray]

    @property
    def free(self) -> bool:
        """Straight and on a leaf any robot motion stays on: its shape may change."""
        return len(self.qs) == 2 and not self.leaf.needs_projection

    @property
    def turns(self) -> bool:
        """A free motion or transport: where a blend is preferably put (approaches, retreats,
        lifts and puts keep their direction)."""
        return self.free and self.kind in TURNING_KINDS


@dataclass
class TimedSegment:
    """A segment's samples (times relative to the chain's start) and its pieces' sample ranges."""

    times: np.ndarray
    qs: np.ndarray
    vs: np.ndarray
    piece_bounds: list[list[int]]


class RobotCoordinates:
    """The robots' active joints as plain coordinates: ``x = q[q_index]``, ``v[v_index] = x_dot``.

    Only for 1-DoF joints (revolute, prismatic): :attr:`ok` is False when an active robot
    joint has another configuration space (free-flyer base, continuous joint); chains are
    then not used.
    """

    def __init__(self, world, robot_v_index: np.ndarray):
        model = world.model
        self.v_index = np.asarray(robot_v_index, dtype=int)
        q_index, ok = [], True
        for v in self.v_index:
            joint = next(j for j in range(1, model.njoints)
                         if model.idx_vs[j] <= v < model.idx_vs[j] + model.nvs[j])
            ok &= model.nqs[joint] == 1 and model.nvs[joint] == 1
            q_index.append(model.idx_qs[joint] + int(v - model.idx_vs[joint]))
        self.q_index = np.asarray(q_index, dtype=int)
        self.ok = bool(ok) and len(self.v_index) > 0


def split_chains(pieces: list[ChainPiece], kinds: list[str], coords: RobotCoordinates) -> list[list[int]]:
    """Indices of ``pieces`` grouped into chains (see the module docstring)."""
    chains: list[list[int]] = []
    for k, piece in enumerate(pieces):
        if chains and not _knot_stops(pieces[k - 1], piece, kinds, coords):
            chains[-1].append(k)
        else:
            chains.append([k])
    return chains


def _direction(a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    chord = b - a
    norm = float(np.linalg.norm(chord))
    return None if norm < 1e-9 else chord / norm


def _end_directions(piece: ChainPiece, coords: RobotCoordinates):
    """(direction leaving the first point, direction reaching the last point) in ``x``."""
    xs = [q[coords.q_index] for q in piece.qs]
    return _direction(xs[0], xs[1]), _direction(xs[-2], xs[-1])


def _knot_stops(before: ChainPiece, after: ChainPiece, kinds, coords) -> bool:
    if before.segment != after.segment and must_stop(kinds[before.segment], kinds[after.segment]):
        return True
    if not (before.free or after.free):
        return True
    u_in, u_out = _end_directions(before, coords)[1], _end_directions(after, coords)[0]
    if u_in is None or u_out is None:
        return True
    return before.free and after.free and float(u_in @ u_out) < -0.5


def _bezier(p0, p1, p2, p3, n: int) -> list[np.ndarray]:
    """Points of a cubic Bezier at ``l = k / n``, k = 1..n-1 (ends excluded)."""
    out = []
    for k in range(1, n):
        t = k / n
        c = 1.0 - t
        out.append(c ** 3 * p0 + 3 * c * c * t * p1 + 3 * c * t * t * p2 + t ** 3 * p3)
    return out


def _knot_directions(chain: list[ChainPiece], coords) -> list[np.ndarray]:
    """The common tangent ``d`` at each interior knot of ``chain`` (knot k joins pieces k, k+1)."""
    out = []
    for before, after in zip(chain[:-1], chain[1:], strict=True):
        u_in, u_out = _end_directions(before, coords)[1], _end_directions(after, coords)[0]
        if before.turns != after.turns:  # the one that turns takes the whole turn
            out.append(u_out if before.turns else u_in)
        elif before.free and after.free:  # the bisector (u_in . u_out >= -0.5: its norm is >= 1)
            out.append((u_in + u_out) / np.linalg.norm(u_in + u_out))
        else:
            out.append(u_in if not before.free else u_out)
    return out


def chain_points(chain: list[ChainPiece], coords, radius: float):
    """Dense points ``x`` of the C1 chain path, and for each piece the index of its last point."""
    directions = _knot_directions(chain, coords)
    xs: list[np.ndarray] = [chain[0].qs[0][coords.q_index]]
    ends: list[int] = []
    for k, piece in enumerate(chain):
        points = [q[coords.q_index] for q in piece.qs]
        if not piece.free:
            xs.extend(points[1:])
            ends.append(len(xs) - 1)
            continue
        a, b = points
        length = float(np.linalg.norm(b - a))
        u = (b - a) / length
        r = min(radius, BLEND_SHARE * length)
        start_d = directions[k - 1] if k > 0 else None
        end_d = directions[k] if k < len(chain) - 1 else None
        if radius == math.inf:  # the whole piece one Bezier: the turns spread over its length
            tangent_a = u if start_d is None else start_d
            tangent_b = u if end_d is None else end_d
            n = max(BLEND_POINTS, math.ceil(length / LINE_STEP))
            xs.extend(_bezier(a, a + LEG * length * tangent_a, b - LEG * length * tangent_b, b, n))
            xs.append(b)
            ends.append(len(xs) - 1)
            continue
        line_a, line_b = (a + r * u if start_d is not None else a), (b - r * u if end_d is not None else b)
        if start_d is not None:
            xs.extend(_bezier(a, a + 0.5 * r * start_d, line_a - 0.5 * r * u, line_a, BLEND_POINTS))
            xs.append(line_a)
        n = max(1, math.ceil(float(np.linalg.norm(line_b - line_a)) / LINE_STEP))
        xs.extend(line_a + (line_b - line_a) * (j / n) for j in range(1, n))
        if end_d is not None:
            xs.append(line_b)
            xs.extend(_bezier(line_b, line_b + 0.5 * r * u, b - 0.5 * r * end_d, b, BLEND_POINTS))
        xs.append(b)
        ends.append(len(xs) - 1)
    return xs, ends


def _parameterize(xs: list[np.ndarray], knots: list[int], vmax, amax, grid_step: float = GRID_STEP):
    """Spline through ``xs`` (chord-length ``s``) and its TOPP-RA parameterization (gridpoints at
    most ``grid_step`` apart), rest to rest; returns (spline, parameterization, s of each knot) or
    None when TOPP-RA fails."""
    import toppra
    from toppra import constraint

    toppra.setup_logging("WARNING")
    points = np.asarray(xs)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    keep = np.concatenate([[True], np.diff(s) > 1e-9])
    index = np.cumsum(keep) - 1  # original point -> kept point
    s, points = s[keep], points[keep]
    spline = toppra.SplineInterpolator(s, points)
    knot_s = np.array(sorted({float(s[index[k]]) for k in knots} | {0.0}))
    base = np.linspace(0.0, s[-1], max(2, math.ceil(s[-1] / grid_step) + 1))
    near = np.min(np.abs(base[:, None] - knot_s[None, :]), axis=1) < 1e-6
    grid = np.union1d(base[~near], knot_s)
    limits = [constraint.JointVelocityConstraint(np.stack([-vmax, vmax], axis=1)),
              constraint.JointAccelerationConstraint(np.stack([-amax, amax], axis=1))]
    law = rest_to_rest_law(limits, spline, grid)
    if law is None:
        return None
    return spline, law, [float(s[index[k]]) for k in knots]


def _piece_times(start: float, end: float, max_dt: float) -> np.ndarray:
    n = max(1, math.ceil((end - start) / max_dt - 1e-9))
    times = start + (end - start) * np.arange(n + 1) / n
    times[-1] = end
    return times


def _sample(world, chain, coords, spline, law: ConstAccelLaw, knot_s, scale: float, max_dt: float):
    """Timed samples of every piece of ``chain`` (times from the chain's start, stretched by
    ``scale``): a list of (times, qs, vs) per piece, knots shared by neighbouring pieces."""
    model = world.model
    grid_t = dict(zip(law.ss.tolist(), law.ts.tolist(), strict=True))
    knot_t = [0.0] + [grid_t[s] for s in knot_s]
    out = []
    for k, piece in enumerate(chain):
        times = _piece_times(scale * knot_t[k], scale * knot_t[k + 1], max_dt)
        at = [law.at(float(t) / scale) for t in times]
        ss = np.array([a[0] for a in at])
        xs, tangents = spline(ss), spline(ss, 1)
        qs = np.empty((len(times), model.nq))
        vs = np.zeros((len(times), model.nv))
        vs[:, coords.v_index] = tangents * (np.array([a[1] for a in at]) / scale)[:, None]
        for i, t in enumerate(times):
            if i == 0 or i == len(times) - 1:
                qs[i] = piece.qs[0] if i == 0 else piece.qs[-1]
                continue
            q = np.array(piece.qs[0], dtype=float)
            q[coords.q_index] = xs[i]
            q = piece.leaf.follow(q)
            qs[i] = _on_leaf(piece.leaf, q, float(t)) if piece.leaf.needs_projection else q
        if k == 0:
            vs[0] = 0.0  # the chain starts and ends at rest
        if k == len(chain) - 1:
            vs[-1] = 0.0
        out.append((times, qs, vs))
    _object_velocities(world, out)
    return out


def _object_velocities(world, timed) -> None:
    """Objects' velocities: central differences over the chain's samples (zero at its ends)."""
    times = np.concatenate([timed[0][0]] + [t[1:] for t, _, _ in timed[1:]])
    qs = np.concatenate([timed[0][1]] + [q[1:] for _, q, _ in timed[1:]])
    slices = [info.v_slice for info in world.objects.values()]
    if not slices:
        return
    velocity = np.zeros((len(times), world.model.nv))
    for i in range(1, len(times) - 1):
        velocity[i] = pin.difference(world.model, qs[i - 1], qs[i + 1]) / (times[i + 1] - times[i - 1])
    start = 0
    for _, _, vs in timed:
        for sl in slices:
            vs[:, sl] = velocity[start:start + len(vs), sl]
        start += len(vs) - 1


def _limit_ratio(world, timed, vmax, amax) -> float:
    """The largest excess over the limits ``taskc check`` tests (1: on a limit), over all pieces:
    velocity, sqrt of the finite-difference acceleration's, position/velocity consistency."""
    limited = np.isfinite(vmax)
    ratio = 0.0
    for times, qs, vs in timed:
        if len(times) < 2:
            continue
        acc = np.diff(vs[:, limited], axis=0) / np.diff(times)[:, None]
        ratio = max(ratio, float(np.max(np.abs(vs[:, limited]) / vmax[limited])),
                    math.sqrt(float(np.max(np.abs(acc) / amax[limited]))),
                    float(np.max(consistency_ratios(world.model, times, qs, vs, vmax))))
    return ratio


def _valid(world, chain, timed, validator) -> bool:
    """Every sample within the joint limits; each piece's sample polyline collision-free on its leaf."""
    for piece, (_, qs, _) in zip(chain, timed, strict=True):
        if not all(world.within_limits(q, 1e-9) for q in qs):
            return False
        validator.use_leaf(piece.leaf.grasped)
        if validator.path_collision(list(qs), piece.leaf.follow):
            return False
    return True


def time_chain(world, chain: list[ChainPiece], coords: RobotCoordinates, vmax, amax, validator,
               max_dt: float = 0.01):
    """Time ``chain`` as one trajectory (module docstring); returns, per piece, (times from the
    piece's start, qs, vs), or None when no blend radius gives a valid trajectory."""
    v_limit, a_limit = LIMIT_MARGIN * vmax[coords.v_index], LIMIT_MARGIN * amax[coords.v_index]
    candidates = []  # every blend radius's TOPP-RA law, tried fastest first
    for order, radius in enumerate(BLEND_RADII):
        xs, ends = chain_points(chain, coords, radius)
        found = _parameterize(xs, ends, v_limit, a_limit)
        if found is not None:
            candidates.append((found[1].duration, order, found, (xs, ends)))
    for _, _, (spline, law, knot_s), (xs, ends) in sorted(candidates, key=lambda c: c[:2]):
        scale = 1.0
        try:
            for attempt in range(5):
                timed = _sample(world, chain, coords, spline, law, knot_s, scale, max_dt)
                ratio = _limit_ratio(world, timed, vmax, amax)
                if ratio <= 1.0 + 1e-9:
                    break
                fine = _parameterize(xs, ends, v_limit, a_limit, FINE_GRID_STEP) if attempt == 0 else None
                if fine is not None:
                    spline, law, knot_s = fine
                else:
                    scale *= ratio * 1.001
        except PlanningError:  # a projected sample that does not return on its leaf
            continue
        if ratio <= 1.0 + 1e-9 and _valid(world, chain, timed, validator):
            return [(times - times[0], qs, vs) for times, qs, vs in timed]
    return None
