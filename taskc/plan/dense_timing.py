"""Time-optimal law along a piece of dense points (a projected piece), by TOPP-RA.

A projected piece (a lift kept vertical, a whole-body motion keeping both feet and the
balance) is stored as dense points ``q_0 .. q_n`` at parameters ``s_0 < .. < s_n``; its timed
samples (:func:`taskc.plan.timing._sample`) interpolate the points and carry the velocity
``v(s) = s_dot T(s)``, ``T`` the linear interpolation of the points' tangents ``T_k`` (averaged
neighbouring chords, in ``v`` coordinates). That is the path model here: ``q'(s) = T(s)``,
``q''(s) = (T_{k+1} - T_k) / (s_{k+1} - s_k)`` on ``[s_k, s_{k+1}]``. Along it, TOPP-RA
(toppra's ``seidel`` solver) maximizes ``s_dot`` under ``|q'_i s_dot| <= vmax_i`` and
``|q'_i s_ddot + q''_i s_dot^2| <= amax_i`` over the limited coordinates, from rest to rest,
with gridpoints at every point and just before each (where the constraint takes the ending
interval's ``q''``): with ``s_ddot`` constant between gridpoints, ``s_dot^2`` is linear in
``s`` there and so is the acceleration, hence bounded by its values at the two ends. The
positions between two points are their interpolation, moving at ``s_dot c_k`` (``c_k`` the
interval's chord), while the stored velocity is ``s_dot T(s)``: ``taskc check`` accepts a
difference up to ``5 % vmax_i + 1e-3``, so ``s_dot`` is also capped per interval where the
tangents differ from the chord (a kink).

One trapezoid over the whole piece (the law of a straight piece) must go everywhere as slowly
as the worst point needs: on a whole-body piece whose projected points jitter (the floating
base's height moving back and forth by a fraction of a millimetre from one point to the next)
it was slowed down uniformly to minutes of motion. This law slows down only where the path
needs it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Gridpoint placed this share of an interval before its end point (the ending interval's q'').
END_SHARE = 1e-3
#: Share of ``taskc check``'s position/velocity consistency tolerance the law keeps to.
CONSISTENCY_MARGIN = 0.9


@dataclass
class ConstAccelLaw:
    """``s(t)``: gridpoints ``ss``, speeds ``sd`` there, constant ``s_ddot`` between them
    (toppra's ``ParametrizeConstAccel`` law), gridpoint times ``ts``; ``scale`` stretches time
    (``s_dot / scale``, ``s_ddot / scale^2``)."""

    ss: np.ndarray
    sd: np.ndarray
    scale: float = 1.0

    def __post_init__(self):
        ds = np.diff(self.ss)
        self.us = (self.sd[1:] ** 2 - self.sd[:-1] ** 2) / (2.0 * ds)
        self.ts = np.concatenate([[0.0], np.cumsum(2.0 * ds / (self.sd[:-1] + self.sd[1:]))])
        self.duration = float(self.ts[-1] * self.scale)

    def at(self, t: float) -> tuple[float, float]:
        """(s, s_dot) at time ``t`` (stretched by ``scale``)."""
        t = t / self.scale
        i = int(np.clip(np.searchsorted(self.ts, t, side="right") - 1, 0, len(self.us) - 1))
        dt = t - self.ts[i]
        s = self.ss[i] + self.sd[i] * dt + 0.5 * self.us[i] * dt * dt
        sdot = max(self.sd[i] + self.us[i] * dt, 0.0) / self.scale
        return float(np.clip(s, self.ss[i], self.ss[i + 1])), float(sdot)

    def stretched(self, scale: float) -> ConstAccelLaw:
        return ConstAccelLaw(self.ss, self.sd, scale)

    @staticmethod
    def switch_times() -> list[float]:
        return []


def _toppra_path(ss: np.ndarray, tangents: np.ndarray):
    """The path model of the module docstring as a toppra geometric path."""
    from toppra.interpolator import AbstractGeometricPath

    class _LinearTangentPath(AbstractGeometricPath):
        def __init__(self):
            self.ss, self.tangents = ss, tangents
            self.slopes = np.diff(tangents, axis=0) / np.diff(ss)[:, None]
            chords = 0.5 * (tangents[:-1] + tangents[1:]) * np.diff(ss)[:, None]
            self.points = np.vstack([np.zeros(tangents.shape[1]), np.cumsum(chords, axis=0)])

        def __call__(self, positions, order=0):
            s = np.atleast_1d(np.asarray(positions, dtype=float))
            k = np.clip(np.searchsorted(self.ss, s, side="right") - 1, 0, len(self.ss) - 2)
            h = (s - self.ss[k])[:, None]
            if order == 0:
                out = self.points[k] + self.tangents[k] * h + 0.5 * self.slopes[k] * h * h
            elif order == 1:
                out = self.tangents[k] + self.slopes[k] * h
            else:
                out = self.slopes[k] if order == 2 else np.zeros_like(self.slopes[k])
            return out[0] if np.ndim(positions) == 0 else out

        @property
        def dof(self):
            return self.tangents.shape[1]

        @property
        def path_interval(self):
            return np.array([self.ss[0], self.ss[-1]])

        @property
        def waypoints(self):
            return self.ss, self.points

    return _LinearTangentPath()


def _speed_caps(chords: np.ndarray, tangents: np.ndarray, tolerance: np.ndarray) -> np.ndarray:
    """Per interval, the largest ``s_dot`` keeping the samples' velocities ``s_dot T(s)`` within
    ``CONSISTENCY_MARGIN * tolerance`` of the positions' own rate ``s_dot c_k`` (``c_k`` the
    interval's chord): ``min_i tolerance_i / max(|c_ki - T_ki|, |c_ki - T_(k+1)i|)``."""
    deviation = np.maximum(np.abs(chords - tangents[:-1]), np.abs(chords - tangents[1:]))
    with np.errstate(divide="ignore"):
        return np.minimum(np.min(CONSISTENCY_MARGIN * tolerance / deviation, axis=1), 1e12)


def _velocity_limits(ss, grid, tangents, vmax, caps):
    """Per gridpoint (a dict by ``s``), joint velocity bounds that also hold ``s_dot`` under the
    speed cap of its interval (both intervals' at a point): ``min(vmax_i, cap |T_i(s)|)``."""
    n = len(ss) - 1
    path = _toppra_path(ss, tangents)
    bounds = {}
    for s, tangent in zip(grid.tolist(), path(grid, 1), strict=True):
        k = int(np.clip(np.searchsorted(ss, s, side="right") - 1, 0, n - 1))
        cap = min(caps[k], caps[k - 1]) if (k > 0 and s == ss[k]) else caps[k]
        limit = np.minimum(vmax, cap * np.abs(tangent)) + 1e-12
        bounds[s] = np.stack([-limit, limit], axis=1)
    return bounds


def dense_law(ss, chords, tangents, vmax: np.ndarray, amax: np.ndarray,
              tolerance: np.ndarray) -> ConstAccelLaw | None:
    """The TOPP-RA law of the module docstring for points at ``ss`` with ``chords`` (one row per
    step) and ``tangents`` (one row per point), over ``v``; velocities within ``tolerance`` of
    the positions' rate (:func:`_speed_caps`); None when no coordinate is limited or TOPP-RA
    fails."""
    import toppra
    from toppra import constraint

    toppra.setup_logging("WARNING")
    ss = np.asarray(ss, dtype=float)
    tangents = np.asarray(tangents, dtype=float)
    chords = np.asarray(chords, dtype=float)
    steps = np.diff(ss) > 1e-12  # a step of no parameter moves no limited coordinate
    keep = np.concatenate([[True], steps])
    ss, tangents, chords = ss[keep], tangents[keep], chords[steps]
    limited = np.isfinite(vmax) & np.isfinite(amax)
    if len(ss) < 2 or not limited.any():
        return None
    tangents, chords = tangents[:, limited], chords[:, limited]
    path = _toppra_path(ss, tangents)
    before_end = ss[1:] - END_SHARE * np.diff(ss)
    grid = np.union1d(ss, before_end)
    bounds = _velocity_limits(ss, grid, tangents, vmax[limited],
                              _speed_caps(chords, tangents, tolerance[limited]))
    limits = [constraint.JointVelocityConstraintVarying(lambda s: bounds[float(s)]),
              constraint.JointAccelerationConstraint(np.stack([-amax[limited], amax[limited]], axis=1))]
    return rest_to_rest_law(limits, path, grid)


def rest_to_rest_law(limits, path, grid: np.ndarray) -> ConstAccelLaw | None:
    """TOPP-RA (``seidel`` solver) on ``path`` under the toppra constraints ``limits`` at the
    gridpoints ``grid``, from rest to rest, as a :class:`ConstAccelLaw`; None when TOPP-RA fails
    or the law would stand still between two gridpoints."""
    from toppra import algorithm

    solver = algorithm.TOPPRA(limits, path, gridpoints=grid, solver_wrapper="seidel")
    solver.compute_parameterization(0.0, 0.0)
    data = solver.problem_data
    if data.return_code != algorithm.ParameterizationReturnCode.Ok or data.sd_vec is None:
        return None
    sd = np.maximum(np.asarray(data.sd_vec, dtype=float), 0.0)
    if np.any(sd[:-1] + sd[1:] <= 0.0):
        return None
    return ConstAccelLaw(grid, sd)
