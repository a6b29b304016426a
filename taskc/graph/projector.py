"""Newton projection of a configuration onto a set of constraints (damped least squares).

One iteration at ``q``: kinematics once (:func:`~taskc.graph.constraints.update_kinematics`),
then the stacked error ``e`` and Jacobian ``J`` of every constraint; if
``||e|| < threshold`` (HPP's criterion, default 1e-4) stop; otherwise, on the
active columns only (``world.active_v``: locked joints never move),
``dv = J^T (J J^T + damping I)^{-1} e`` (LAPACK ``dposv``), ``q <- pin.integrate(q, -dv)``
(quaternions stay unit), then ``q`` is clamped to the joint limits. A step that
does not decrease the error is halved (up to 4 times) before it is taken anyway.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from taskc.graph.constraints import Constraint, update_kinematics


@dataclass
class ProjectionResult:
    q: np.ndarray
    success: bool
    residual: float  # norm of the stacked error at q
    iterations: int  # Newton iterations, summed over restarts
    restarts: int = 0
    evaluations: int = 0  # kinematics + error + Jacobian evaluations (line search included)


def _normalize(constraints) -> list[tuple[Constraint, np.ndarray | None]]:
    out = []
    for item in constraints:
        if isinstance(item, Constraint):
            out.append((item, None))
        else:
            constraint, rhs = item
            out.append((constraint, None if rhs is None else np.asarray(rhs, dtype=float)))
    return out


class Projector:
    """Damped least-squares projector over a :class:`~taskc.world.World` (see module docstring).

    ``project(q0, constraints, rng=None, restarts=0)``: ``constraints`` is a list of
    :class:`Constraint` (right-hand side zero) or ``(constraint, rhs)`` pairs. On
    failure and with ``restarts > 0`` and an ``rng``, it starts again from
    ``world.random_configuration(rng)`` (locked joints kept). Steps are clamped to the planning
    limits (``World.planning_lower``/``planning_upper``), or to the model's with ``keep_margin=False``.
    """

    def __init__(self, world, threshold: float = 1e-4, max_iterations: int = 40, damping: float = 1e-3,
                 keep_margin: bool = True):
        self.world = world
        self.model = world.model
        self.data = self.model.createData()
        self.threshold = float(threshold)
        self.max_iterations = int(max_iterations)
        self.damping = float(damping)
        self.active = np.flatnonzero(world.active_v)
        lower, upper = self.model.lowerPositionLimit, self.model.upperPositionLimit
        with np.errstate(over="ignore"):
            limited = np.isfinite(lower) & np.isfinite(upper) & (np.abs(upper) < 1e10) & (np.abs(lower) < 1e10)
        self._limited = np.flatnonzero(limited)
        if keep_margin:  # the limits less the planner's joint-limit margin (World.planning_lower)
            lower, upper = world.planning_lower, world.planning_upper
        self._lower = lower[self._limited].copy()
        self._upper = upper[self._limited].copy()
        self._v = np.zeros(self.model.nv)
        self._mask = world.active_v.astype(float)

    def residual(self, q: np.ndarray, constraints) -> float:
        items = _normalize(constraints)
        update_kinematics(self.model, self.data, q)
        return float(np.linalg.norm(np.concatenate(
            [c.difference(c.compute(self.data)[0], rhs) for c, rhs in items] or [np.zeros(0)])))

    def _evaluate(self, q, items, e, J):
        update_kinematics(self.model, self.data, q)
        row = 0
        data = self.data
        for constraint, rhs in items:
            value, jac = constraint.compute(data)
            end = row + constraint.dim
            e[row:end] = constraint.difference(value, rhs)
            J[row:end] = jac
            row = end
        return float(np.sqrt(e @ e))

    def _solve(self, q, items, e, J, damping):
        model, v, mask = self.model, self._v, self._mask
        limited, lower, upper = self._limited, self._lower, self._upper
        dposv, integrate, clip = lapack.dposv, pin.integrate, np.clip
        evaluations = 1
        norm = self._evaluate(q, items, e, J)
        for iteration in range(self.max_iterations):
            if norm < self.threshold:
                return q, True, norm, iteration, evaluations
            J *= mask  # locked joints: zero columns, hence a zero step
            A = J @ J.T
            A += damping
            _, x, _info = dposv(A, e)
            np.dot(-x, J, out=v)
            step = 1.0
            for _ in range(5):
                candidate = integrate(model, q, v if step == 1.0 else step * v)
                candidate[limited] = clip(candidate[limited], lower, upper)
                new_norm = self._evaluate(candidate, items, e, J)
                evaluations += 1
                if new_norm < norm:
                    break
                step *= 0.5
            q, norm = candidate, new_norm
        return q, norm < self.threshold, norm, self.max_iterations, evaluations

    def project(self, q0: np.ndarray, constraints, rng: np.random.Generator | None = None,
                restarts: int = 0) -> ProjectionResult:
        items = _normalize(constraints)
        dim = sum(c.dim for c, _ in items)
        q = np.array(q0, dtype=float)
        if dim == 0:
            return ProjectionResult(q, True, 0.0, 0)
        e = np.empty(dim)
        J = np.empty((dim, self.model.nv))
        damping = self.damping * np.eye(dim)
        total = evaluations = 0
        for attempt in range(restarts + 1):
            q, success, norm, iterations, count = self._solve(q, items, e, J, damping)
            total += iterations
            evaluations += count
            if success or rng is None or attempt == restarts:
                return ProjectionResult(q, success, norm, total, attempt, evaluations)
            q = self.world.random_configuration(rng)
        raise AssertionError("unreachable")
