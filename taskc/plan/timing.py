"""Time parameterization: each straight piece of the path, rest to rest, time-optimal.

A piece is a (projected) straight interpolation ``qa -> qb`` on a leaf, parameter
``s`` in [0, 1]. Along a straight line in joint space the time-optimal motion
under box velocity and acceleration limits is a trapezoidal (or triangular)
profile of ``s`` with ``s_dot_max = min_i vmax_i / |dq_i/ds|`` and
``s_ddot_max = min_i amax_i / |dq_i/ds|``: the same result as toppra's
``ParametrizeConstAccel`` on that line (see FACTS), in microseconds, exactly on
the collision-checked path. The trajectory is C1 (continuous velocity,
piecewise-constant acceleration); every piece starts and ends at rest.

For projected pieces (the robot's joints also bend to keep a constraint, e.g.
a vertical lift, or a whole-body motion), ``dq/ds`` is taken from the dense
projected points, ``s`` from the time each step needs at the velocity limits
(:func:`time_parameter`), and the law is TOPP-RA's along them
(:mod:`taskc.plan.dense_timing`: it slows down only where the points need it); the
sampled velocities and accelerations are then measured and the piece is slowed
down (time stretched uniformly) until every limit holds on the samples.

Limits: ``model.velocityLimit * robots[].velocity_scale`` and
``robots[].acceleration_limit`` on the robots' active joints; objects have none.
Samples are taken at the piece ends and at most ``max_dt`` (10 ms) apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from taskc.errors import PlanningError
from taskc.graph.tolerances import exceeds, satisfied
from taskc.plan.dense_timing import dense_law
from taskc.world import World


def joint_limits(world: World) -> tuple[np.ndarray, np.ndarray]:
    """(vmax, amax) over v: robots' active joints limited, everything else infinite."""
    model = world.model
    vmax = np.full(model.nv, np.inf)
    amax = np.full(model.nv, np.inf)
    object_joints = {info.joint_id for info in world.objects.values()}
    robots = {r.name: r for r in world.spec.robots}
    for j in range(1, model.njoints):
        if j in object_joints:
            continue
        robot = robots.get(model.names[j].split("/", 1)[0])
        if robot is None:
            continue
        start, count = model.idx_vs[j], model.nvs[j]
        limit = np.asarray(model.velocityLimit[start:start + count], dtype=float)
        limit = np.where((limit > 0) & (limit < 1e10), limit, 1.0)
        vmax[start:start + count] = limit * robot.velocity_scale
        amax[start:start + count] = robot.acceleration_limit
    vmax[~world.active_v] = np.inf
    amax[~world.active_v] = np.inf
    return vmax, amax


@dataclass
class Profile:
    """Trapezoidal profile of ``s`` from 0 to 1: peak speed ``V``, acceleration ``A``."""

    V: float
    A: float

    def __post_init__(self):
        if self.V * self.V / self.A >= 1.0:  # triangle
            self.ta = math.sqrt(1.0 / self.A)
            self.V = self.A * self.ta
            self.tc = 0.0
        else:
            self.ta = self.V / self.A
            self.tc = (1.0 - self.V * self.ta) / self.V
        self.duration = 2.0 * self.ta + self.tc

    def at(self, t: float) -> tuple[float, float]:
        """(s, s_dot) at time ``t``."""
        A, V, ta, tc, T = self.A, self.V, self.ta, self.tc, self.duration
        if t <= 0.0:
            return 0.0, 0.0
        if t >= T:
            return 1.0, 0.0
        if t < ta:
            return 0.5 * A * t * t, A * t
        if t < ta + tc:
            return 0.5 * A * ta * ta + V * (t - ta), V
        r = T - t
        return 1.0 - 0.5 * A * r * r, A * r

    def switch_times(self) -> list[float]:
        return [self.ta, self.ta + self.tc]


@dataclass
class TimedPiece:
    times: np.ndarray  # relative to the piece start
    qs: np.ndarray
    vs: np.ndarray
    duration: float


def _chords(model, qs, ss) -> list[np.ndarray]:
    """dq/ds (in v coordinates) of each step between two dense points."""
    return [pin.difference(model, qs[k], qs[k + 1]) / max(ss[k + 1] - ss[k], 1e-12) for k in range(len(qs) - 1)]


def _tangents(model, qs, ss, chords=None):
    """dq/ds (in v coordinates) at each dense point: averaged neighbouring chords."""
    chords = _chords(model, qs, ss) if chords is None else chords
    if not chords:
        return [np.zeros(model.nv)]
    tangents = [chords[0]]
    for k in range(1, len(chords)):
        tangents.append(0.5 * (chords[k - 1] + chords[k]))
    tangents.append(chords[-1])
    return tangents


def rest_to_rest_duration(world: World, leaf, qs: list[np.ndarray], ss: list[float], vmax: np.ndarray,
                          amax: np.ndarray) -> float:
    """What :func:`time_piece` gives as duration, without the samples where that is exact: a
    straight piece on a leaf that needs no projection takes its trapezoid at once (its samples
    always meet the limits); any other piece is timed."""
    if len(qs) == 2 and (leaf is None or not leaf.needs_projection) and ss[-1] > 0:
        V, A = _peak_rates(world.model, qs, ss, vmax, amax)
        return Profile(V, A).duration
    return time_piece(world, leaf, qs, ss, vmax, amax).duration


def time_parameter(model, qs, ss, vmax: np.ndarray) -> np.ndarray:
    """The parameter ``s`` in [0, 1] a piece of dense points ``qs`` is timed along.

    The planner's ``ss`` is the parameter of the straight line the points were projected from:
    where the projection lags and then catches up (a whole-body leaf's last point, reached in
    a step thousands of times longer than the parameter's), ``dq/ds`` peaks there and the
    trapezoid of the whole piece slows down to it. Instead, each step ``k`` gets the time its
    slowest coordinate needs at its velocity limit, ``max_i |dq_ik| / vmax_i`` (the limited
    coordinates, Pinocchio's ``difference``), normalized to 1, so that ``|dq_i/ds| <= vmax_i S``
    on every chord (``S`` the sum). A straight piece (two points), or one whose limited
    coordinates do not move, keeps ``ss``.
    """
    ss = np.asarray(ss, dtype=float)
    limited = np.isfinite(vmax)
    if len(qs) <= 2 or not limited.any():
        return ss
    steps = np.array([np.max(np.abs(pin.difference(model, qs[k], qs[k + 1])[limited]) / vmax[limited])
                      for k in range(len(qs) - 1)])
    if steps.sum() <= 0.0:
        return ss
    out = np.concatenate([[0.0], np.cumsum(steps) / steps.sum()])
    out[-1] = 1.0
    return out


def _peak_rates(model, qs, ss, vmax, amax, tangents=None) -> tuple[float, float]:
    """``s_dot_max = min_i vmax_i / max|dq_i/ds|`` and ``s_ddot_max`` likewise (1, 1 when no
    limited coordinate moves)."""
    tangents = _tangents(model, qs, np.asarray(ss, dtype=float)) if tangents is None else tangents
    peak = np.max(np.abs(np.array(tangents)), axis=0)
    limited = np.isfinite(vmax) & (peak > 1e-12)
    if not limited.any():
        return 1.0, 1.0
    return float(np.min(vmax[limited] / peak[limited])), float(np.min(amax[limited] / peak[limited]))


def time_piece(world: World, leaf, qs: list[np.ndarray], ss: list[float], vmax: np.ndarray,
               amax: np.ndarray, max_dt: float = 0.01) -> TimedPiece:
    """Time one piece (dense points ``qs`` at parameters ``ss`` on ``leaf``) rest to rest: a
    straight piece by its trapezoid, a piece of dense points by the TOPP-RA law along them
    (:mod:`taskc.plan.dense_timing`; the trapezoid if TOPP-RA fails)."""
    model = world.model
    ss = time_parameter(model, qs, ss, vmax)
    if len(qs) < 2 or ss[-1] <= 0:
        q = np.array(qs[0])
        return TimedPiece(np.array([0.0]), q[None, :], np.zeros((1, model.nv)), 0.0)
    chords = _chords(model, qs, ss)
    tangents = _tangents(model, qs, ss, chords)
    V, A = _peak_rates(model, qs, ss, vmax, amax, tangents)
    tolerance = CONSISTENCY_SHARE * vmax + CONSISTENCY_FLOOR
    law = dense_law(ss, chords, tangents, vmax, amax, tolerance) if len(qs) > 2 else None
    scale = 1.0
    for attempt in range(MAX_SLOWDOWNS):
        profile = Profile(V / scale, A / scale ** 2) if law is None else law.stretched(scale)
        piece = _sample(world, leaf, qs, ss, tangents, profile, max_dt)
        ratio = _limit_ratio(piece, vmax, amax, model)
        if ratio <= 1.0 + 1e-9:
            return piece
        # the sampled peaks move with the grid: past the first tries, overshoot the ratio a little
        scale *= ratio * (1.001 if attempt < 4 else 1.02)
    raise PlanningError(f"a piece of {len(qs)} points could not be timed within the joint limits "
                        f"after {MAX_SLOWDOWNS} slow-downs (last excess ratio {ratio:.6g})")


#: How many times :func:`time_piece` slows a piece down before giving up on it.
MAX_SLOWDOWNS = 24


#: Between two samples, the mean velocity of the positions and the mean of the two sampled
#: velocities may differ by this share of the velocity limit plus this floor (rad/s or m/s):
#: what ``taskc check`` accepts, and what timing slows a piece down to keep.
CONSISTENCY_SHARE, CONSISTENCY_FLOOR = 0.05, 1e-3


def consistency_ratios(model, times, qs, vs, vmax) -> np.ndarray:
    """Per sample interval: ``max_i |dq_i / dt - (v_i + v'_i) / 2| / (share vmax_i + floor)`` over
    the limited joints (above 1: ``taskc check`` refuses the interval)."""
    limited = np.isfinite(vmax)
    if len(times) < 2 or not limited.any():
        return np.zeros(max(len(times) - 1, 0))
    dt = np.diff(times)[:, None]
    mean = np.array([pin.difference(model, qs[k], qs[k + 1]) for k in range(len(qs) - 1)]) / dt
    expected = 0.5 * (vs[:-1] + vs[1:])
    tolerance = CONSISTENCY_SHARE * vmax[limited] + CONSISTENCY_FLOOR
    return np.max(np.abs(mean - expected)[:, limited] / tolerance, axis=1)


def _limit_ratio(piece: TimedPiece, vmax, amax, model) -> float:
    limited = np.isfinite(vmax)
    if len(piece.times) < 2 or not limited.any():
        return 0.0
    rv = float(np.max(np.abs(piece.vs[:, limited]) / vmax[limited]))
    dt = np.diff(piece.times)[:, None]
    acc = np.diff(piece.vs[:, limited], axis=0) / np.maximum(dt, 1e-12)
    ra = float(np.max(np.abs(acc) / amax[limited]))
    # positions and velocities disagree at a kink of a projected piece: slowing down shrinks the gap
    rc = float(np.max(consistency_ratios(model, piece.times, piece.qs, piece.vs, vmax)))
    return max(rv, math.sqrt(ra), rc)


def _on_leaf(leaf, q: np.ndarray, t: float, movable: bool = True) -> np.ndarray:
    """``q`` (interpolated, objects following) on ``leaf`` under the checker's own test.

    A stored sample must satisfy what ``taskc check`` verifies: the leaf's stacked
    residual below its threshold (:func:`~taskc.graph.tolerances.satisfied`). A projected
    piece is projected at the sample, with four times the iterations if the first try
    stalls (unless ``movable`` is False: a piece's ends are kept); a sample that still
    fails is refused (a PlanningError), never stored.
    """
    if satisfied(leaf.residual(q), leaf.threshold):
        return q
    if leaf.needs_projection and movable:
        for iterations in (None, 4 * leaf.max_iterations):
            q, _ = leaf.project(q, iterations)
            if satisfied(leaf.residual(q), leaf.threshold):
                return q
    raise PlanningError(f"timing transition `{leaf.transition.name}`: the sample at t={t:.4f}s of a "
                        f"piece leaves its leaf (error {exceeds(leaf.residual(q), leaf.threshold)}); "
                        "plan again with another seed")


def _sample(world, leaf, qs, ss, tangents, profile: Profile, max_dt: float) -> TimedPiece:
    model = world.model
    T = profile.duration
    n = max(1, math.ceil(T / max_dt - 1e-9))
    switches = [t for t in profile.switch_times() if 0 < t < T]
    candidates = sorted([k * T / n for k in range(n + 1)] + switches)
    # Merge times closer than 1 ns (a triangle profile's two switches coincide; a switch may fall on
    # the grid): the plan file rounds times to 12 decimals, where near-equal samples would collide.
    times = [candidates[0]]
    for t in candidates[1:]:
        if t - times[-1] > 1e-9:
            times.append(t)
    times[-1] = T
    times = np.array(times)
    out_q = np.empty((len(times), model.nq))
    out_v = np.zeros((len(times), model.nv))
    last = len(qs) - 1
    for i, t in enumerate(times):
        s, sdot = profile.at(float(t))
        if i == 0 or i == len(times) - 1:  # the piece's ends: nodes, shared with its neighbours
            out_q[i] = qs[0] if i == 0 else qs[-1]
            if leaf is not None:
                _on_leaf(leaf, out_q[i], float(t), movable=False)
            continue
        k = int(np.clip(np.searchsorted(ss, s, side="right") - 1, 0, last - 1))
        span = ss[k + 1] - ss[k]
        alpha = 0.0 if span <= 0 else (s - ss[k]) / span
        q = pin.interpolate(model, qs[k], qs[k + 1], float(np.clip(alpha, 0.0, 1.0)))
        # the search's projected points may lie a hair past a joint limit (TALOS seed 17: 1.8e-6 rad):
        # the sample is put back within them and then checked on its leaf like any other
        limited = world.limited
        q[limited] = np.clip(q[limited], model.lowerPositionLimit[limited], model.upperPositionLimit[limited])
        if leaf is not None:
            q = _on_leaf(leaf, leaf.follow(q), float(t))
        out_q[i] = q
        tangent = (1 - alpha) * tangents[k] + alpha * tangents[k + 1]
        out_v[i] = sdot * tangent
    # objects' velocities (and coordinates the tangent misses): central differences of the samples
    objects = [info.v_slice for info in world.objects.values()]
    for i in range(1, len(times) - 1):
        dt = times[i + 1] - times[i - 1]
        diff = pin.difference(model, out_q[i - 1], out_q[i + 1]) / dt
        for sl in objects:
            out_v[i, sl] = diff[sl]
    return TimedPiece(times, out_q, out_v, T)
