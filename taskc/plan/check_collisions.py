"""The plan checker's collision sweep over one segment's stored samples (``taskc check``).

The samples ``q_0 .. q_n`` of a segment are joined by the straight interpolation on the
segment's leaf (robot joints interpolated, objects following it). For a collision pair ``p``:

* ``travel_p(k)`` = ``sum_{i<k} |difference(q_i, q_{i+1})| @ M[:, p]`` bounds how far the two
  bodies of ``p`` move relative to each other from ``q_0`` to ``q_k``, and, linearly, to any
  point between two samples (``M``: the leaf's motion bound matrix, the planner's
  :meth:`~taskc.plan.bounds.SphereBounds.motion_matrix`; a Lipschitz bound of the pair's
  distance in the joint motion);
* a lower bound ``d`` of ``p``'s distance at sample ``j`` (the planner's sphere bounds, coal
  where they prove nothing) proves ``p`` free at every point whose travel from ``q_j`` is
  below ``d``. The pair is bounded again only at the first sample ``m`` where
  ``travel_p(m) - travel_p(j) >= d``; with the bound ``d_m`` there, the stretch from ``q_j`` to
  ``q_m`` is free when ``d + d_m > travel_p(m) - travel_p(j)`` (every point lies within one of
  the two balls). Otherwise the last interval ``(q_{m-1}, q_m)`` is handed back, for coal at
  points ``fine_step`` apart (the checker's discretized resolution).

Pairs far apart are thus bounded a few times per segment instead of at every sample and
every point between; close pairs (fingers about a grasped object) are bounded at every
sample, and their intervals tested with coal as before. Every pair is bounded at the
segment's first sample. Pairs whose relative pose the leaf keeps constant (an object in
placement and its support, a grasped object and its gripper's link) are bounded there too,
and again at every sample only when that bound is below :attr:`CollisionSweep.drift_margin`:
the checker verifies at each sample that objects drift less than the threshold from where
the leaf keeps them, which moves such a pair by less than the margin.

What is shared with the planner: the pair bounds (sphere model, coal's bound, exact
distance for primitive pairs), the motion bound matrix. What is the checker's own: the path
(the stored timed samples, not the planner's pieces), this forward sweep over samples with
per-pair budgets (the planner certifies its pieces by a breadth-first dichotomy on its own
polyline), and the discretization at ``fine_step`` where bounds do not cover an interval.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

#: Above this many pairs to bound at one sample, the vectorized sphere bounds go first (coal
#: alone below: plain calls beat numpy's overhead on a handful of pairs).
SPHERES_FROM = 30


@dataclass
class SweepResult:
    """What a sweep found: colliding pairs per sample index, pairs to test between samples per
    interval index (interval ``k`` joins samples ``k`` and ``k + 1``), and its cost."""

    collisions: dict[int, list[int]] = field(default_factory=dict)
    between: dict[int, list[int]] = field(default_factory=dict)
    pair_bounds: int = 0
    configurations: int = 0


class CollisionSweep:
    """Per-pair bounds carried along a segment's samples (see the module docstring)."""

    def __init__(self, validator, threshold: float):
        self.validator = validator
        self.spheres = validator.context.sphere_bounds
        self.model = validator.model
        self.n_pairs = len(validator.cm.collisionPairs)
        objects = validator.world.objects.values()
        radii = self.spheres.geom_radius
        radius = max((float(radii[g]) for info in objects for g in info.geometries
                      if np.isfinite(radii[g])), default=0.0)
        #: A pair the leaf keeps rigid moves by less than this at a sample whose objects drift by
        #: less than the threshold (an SE(3) log below ``t`` moves a point at ``r`` from the
        #: object's origin by at most about ``t (1 + r)``; twice that, twice again for safety).
        self.drift_margin = 4.0 * threshold * (1.0 + radius)
        self._columns: dict = {}  # per leaf (its grasps): distinct motion columns, each pair's

    # ---------------------------------------------------------------- bounds

    def bounds(self, q: np.ndarray, pairs: np.ndarray, result: SweepResult) -> np.ndarray:
        """Lower bounds of ``pairs`` at ``q`` (aligned; ``-1`` for a pair that collides)."""
        result.configurations += 1
        result.pair_bounds += len(pairs)
        if len(pairs) > SPHERES_FROM:
            lb = self.spheres.lower_bounds_of(q, pairs)
            weak = np.flatnonzero(lb <= 0.0)
        else:
            lb = np.full(len(pairs), -np.inf)
            weak = np.arange(len(pairs))
        if len(weak):
            coal = self.validator.coal_bounds(q, pairs.take(weak).tolist())
            lb[weak] = np.maximum(lb.take(weak), [-1.0 if b is None else b for b in coal])
        return lb

    # ---------------------------------------------------------------- sweep

    def run(self, qs: np.ndarray, dq: np.ndarray, active: np.ndarray, key,
            drifted: frozenset[int] = frozenset()) -> SweepResult:
        """Sweep the samples ``qs`` ((n + 1, nq)) whose successive differences are ``dq`` ((n, nv)),
        the leaf's active pairs being ``active`` (the validator's current leaf, whose grasps are
        ``key``: :func:`~taskc.plan.validation.grasp_key`). At the samples ``drifted`` (an
        object off its leaf: a violation already) every pair the leaf keeps rigid is bounded."""
        result = SweepResult()
        n = len(qs) - 1
        inactive = np.setdiff1d(np.arange(self.n_pairs), active)
        self._rigid_pairs(qs, inactive, result, drifted)
        if not len(active):
            return result
        travel, column = self._travel(dq, active, key)
        schedule = _Schedule(travel, column)
        bound = self.bounds(qs[0], active, result)
        self._collide(result, 0, active, bound)
        anchor = np.zeros(len(active), dtype=int)
        due: list[list[np.ndarray]] = [[] for _ in range(n + 2)]
        schedule.queue(due, np.arange(len(active)), 0, bound)
        for m in range(1, n + 1):
            if not due[m]:
                continue
            positions = np.concatenate(due[m])
            pairs = active.take(positions)
            new = self.bounds(qs[m], pairs, result)
            self._collide(result, m, pairs, new)
            cols = column.take(positions)
            moved = travel[m].take(cols) - travel[anchor.take(positions), cols]
            old = bound.take(positions)
            open_ = (old + new <= moved) & ((old >= 0) | (new >= 0))
            if open_.any():
                result.between.setdefault(m - 1, []).extend(pairs[open_].tolist())
            anchor[positions] = m
            bound[positions] = new
            schedule.queue(due, positions, m, new)
        return result

    def _rigid_pairs(self, qs: np.ndarray, inactive: np.ndarray, result: SweepResult,
                     drifted: frozenset[int]) -> None:
        """Pairs the leaf keeps rigid: bounded at the first sample, at every sample when close, all
        of them at a sample where an object drifted off the leaf."""
        if not len(inactive):
            return
        first = self.bounds(qs[0], inactive, result)
        self._collide(result, 0, inactive, first)
        close = inactive[first <= self.drift_margin]
        for m in range(1, len(qs)):
            pairs = inactive if m in drifted else close
            if len(pairs):
                self._collide(result, m, pairs, self.bounds(qs[m], pairs, result))

    @staticmethod
    def _collide(result: SweepResult, m: int, pairs: np.ndarray, bound: np.ndarray) -> None:
        hit = pairs[bound < 0]
        if len(hit):
            result.collisions.setdefault(m, []).extend(hit.tolist())

    def _travel(self, dq: np.ndarray, active: np.ndarray, key) -> tuple[np.ndarray, np.ndarray]:
        """``travel`` ((n + 1, columns)) per distinct motion column (pairs of the same two bodies
        share one: batching by body), and each active pair's column."""
        if key not in self._columns:
            matrix = self.validator.leaf_motion_matrix()
            distinct, column = np.unique(matrix.take(active, axis=1).T, axis=0, return_inverse=True)
            self._columns[key] = (np.ascontiguousarray(distinct.T), column.reshape(-1))
        columns, column = self._columns[key]
        per_interval = np.abs(dq) @ columns
        travel = np.vstack([np.zeros((1, columns.shape[1])), np.cumsum(per_interval, axis=0)])
        return travel, column


class _Schedule:
    """When each pair's bound runs out: the first sample whose travel from the pair's anchor
    reaches its bound (one sorted search over every column's travel laid end to end)."""

    def __init__(self, travel: np.ndarray, column: np.ndarray):
        self.travel, self.column = travel, column
        self.n = len(travel) - 1
        self.width = float(travel[self.n].max()) + 2.0  # above any column's travel
        self.flat = (travel + self.width * np.arange(travel.shape[1])).T.ravel()

    def queue(self, due: list[list[np.ndarray]], positions: np.ndarray, m: int,
              bound: np.ndarray) -> None:
        """Queue each pair bounded at sample ``m`` at the first later sample its bound no longer
        covers (never when it covers the segment's end); a colliding or touching one at
        ``m + 1``."""
        n = self.n
        if m == n:
            return
        cols = self.column.take(positions)
        end = self.travel[n].take(cols)
        target = np.minimum(self.travel[m].take(cols) + np.maximum(bound, 0.0), end + 1.0)
        index = np.searchsorted(self.flat, target + self.width * cols, side="left") - cols * (n + 1)
        index = np.where(bound > 0.0, np.maximum(index, m + 1), m + 1)
        for k in np.unique(index[index <= n]).tolist():
            due[k].append(positions[index == k])


def differences(model, qs: np.ndarray) -> np.ndarray:
    """``difference(q_k, q_{k+1})`` of successive samples ((n, nv))."""
    if len(qs) < 2:
        return np.zeros((0, model.nv))
    return np.array([pin.difference(model, qs[k], qs[k + 1]) for k in range(len(qs) - 1)])
