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

from bisect import bisect_left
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
        self.n_pairs = len(validator.cm.collisionPairs)
        objects = validator.world.objects.values()
        radii = self.spheres.geom_radius
        radius = max((float(radii[g]) for info in objects for g in info.geometries
                      if np.isfinite(radii[g])), default=0.0)
        #: A pair the leaf keeps rigid moves by less than this at a sample whose objects drift by
        #: less than the threshold (an SE(3) log below ``t`` moves a point at ``r`` from the
        #: object's origin by at most about ``t (1 + r)``; twice that, twice again for safety).
        self.drift_margin = 4.0 * threshold * (1.0 + radius)
        #: per leaf (its grasps): the distinct motion columns of its active pairs, each pair's
        self._columns: dict = {}
        #: pairs whose collision bound once left an interval open that their exact distance closed:
        #: bounded by that distance from then on (meshes whose coal collision bound is millimetres
        #: below their distance); pairs whose exact distance did not close it are not tried again
        self.exact: set[int] = set()
        self._tried: set[int] = set()

    # ---------------------------------------------------------------- bounds

    def bounds(self, q: np.ndarray, pairs: list[int], result: SweepResult,
               need: np.ndarray | float = np.inf) -> list[float]:
        """Lower bounds of ``pairs`` at ``q`` (aligned; ``-1`` for a pair that collides).

        Many pairs: the coarse bound (one sphere per geometry) first, the per-sphere bound where
        it is below the pair's ``need`` (a bound above it is worth no more), coal where the
        spheres prove nothing; a few pairs: coal alone. Pairs in :attr:`exact`: coal's distance.
        """
        result.configurations += 1
        result.pair_bounds += len(pairs)
        if len(pairs) <= SPHERES_FROM:
            coal = self.validator.coal_bounds(q, pairs, self.exact)
            return [-1.0 if b is None else b for b in coal]
        index = np.asarray(pairs, dtype=int)
        lb = self.spheres.coarse_lower_bounds(q, index)
        fine = np.flatnonzero(lb < need)
        if len(fine):
            lb[fine] = self.spheres.lower_bounds_of(q, index.take(fine))  # >= the coarse bound
        weak = (lb <= 0.0).tolist()
        if self.exact:
            weak = [w or p in self.exact for w, p in zip(weak, pairs, strict=True)]
        out = lb.tolist()
        refine = [i for i, w in enumerate(weak) if w]
        if refine:
            coal = self.validator.coal_bounds(q, [pairs[i] for i in refine], self.exact)
            for i, b in zip(refine, coal, strict=True):
                out[i] = -1.0 if b is None else max(out[i], b)
        return out

    # ---------------------------------------------------------------- sweep

    def run(self, qs: np.ndarray, dq: np.ndarray, active: np.ndarray, key,
            drifted: frozenset[int] = frozenset()) -> SweepResult:
        """Sweep the samples ``qs`` ((n + 1, nq)) whose successive differences are ``dq`` ((n, nv)),
        the leaf's active pairs being ``active`` (the validator's current leaf, whose grasps are
        ``key``: :func:`~taskc.plan.validation.grasp_key`). At the samples ``drifted`` (an
        object off its leaf: a violation already) every pair the leaf keeps rigid is bounded."""
        result = SweepResult()
        n = len(qs) - 1
        rigid = np.ones(self.n_pairs, dtype=bool)
        rigid[active] = False
        inactive = np.flatnonzero(rigid)
        self._rigid_pairs(qs, inactive, result, drifted)
        if not len(active):
            return result
        travel, column = self._travel(dq, active, key)
        state = _Budgets(travel, column, active.tolist())
        first = self.bounds(qs[0], state.pairs, result, travel[n].take(column))
        self._collide(result, 0, state.pairs, first)
        for i, b in enumerate(first):
            state.settle(i, 0, b)
        lanes, columns, anchor, bound, due = state.lanes, state.column, state.anchor, state.bound, \
            state.due
        for m in range(1, n + 1):  # the planner-independent hot loop: plain Python, inlined
            positions = due[m]
            if not positions:
                continue
            pairs = [state.pairs[i] for i in positions]
            need = np.array([lanes[columns[i]][n] - lanes[columns[i]][m] for i in positions]) \
                if len(pairs) > SPHERES_FROM else np.inf
            new = self.bounds(qs[m], pairs, result, need)
            self._collide(result, m, pairs, new)
            opened = []
            for i, b in zip(positions, new, strict=True):
                lane, old = lanes[columns[i]], bound[i]
                if old + b <= lane[m] - lane[anchor[i]] and (old >= 0 or b >= 0):
                    opened.append((i, b))  # the stretch since the anchor is not covered
                    continue
                anchor[i], bound[i] = m, b  # :meth:`_Budgets.settle`, inlined
                if m < n:
                    k = m + 1 if b <= 0.0 else bisect_left(lane, lane[m] + b, m + 1)
                    if k <= n:
                        due[k].append(i)
            if opened:
                self._tighten(qs, m, state, opened, result)
        return result

    def _tighten(self, qs, m: int, state: _Budgets, opened, result: SweepResult) -> None:
        """Interval ``(q_{m-1}, q_m)`` left open by the bounds of ``opened`` (position, bound at
        ``q_m``): pairs not tried yet are bounded again at both ends by their exact distance and
        keep it (:attr:`exact`) when it closes the interval; those still open go to coal between
        the samples. Every pair of ``opened`` is anchored at ``q_m``."""
        fresh = [(i, b) for i, b in opened if state.pairs[i] not in self._tried]
        still = []
        for i, b in opened:
            if state.pairs[i] in self._tried:
                still.append(state.pairs[i])
                state.settle(i, m, b)
        if fresh:
            pairs = [state.pairs[i] for i, _ in fresh]
            self._tried.update(pairs)
            self.exact.update(pairs)
            before = self.bounds(qs[m - 1], pairs, result)
            after = self.bounds(qs[m], pairs, result)
            for (i, _), p, b0, b1 in zip(fresh, pairs, before, after, strict=True):
                lane = state.lanes[state.column[i]]
                if not b0 + b1 > lane[m] - lane[m - 1]:
                    still.append(p)
                    self.exact.discard(p)  # close for real: the distance is not worth its cost
                state.settle(i, m, b1)
        if still:
            result.between.setdefault(m - 1, []).extend(still)

    def _rigid_pairs(self, qs: np.ndarray, inactive: np.ndarray, result: SweepResult,
                     drifted: frozenset[int]) -> None:
        """Pairs the leaf keeps rigid: bounded at the first sample, at every sample when close, all
        of them at a sample where an object drifted off the leaf."""
        if not len(inactive):
            return
        every = inactive.tolist()
        first = self.bounds(qs[0], every, result, 2.0 * self.drift_margin)
        self._collide(result, 0, every, first)
        close = [p for p, b in zip(every, first, strict=True) if b <= self.drift_margin]
        for m in range(1, len(qs)):
            pairs = every if m in drifted else close
            if pairs:
                self._collide(result, m, pairs, self.bounds(qs[m], pairs, result))

    @staticmethod
    def _collide(result: SweepResult, m: int, pairs: list[int], bound: list[float]) -> None:
        hit = [p for p, b in zip(pairs, bound, strict=True) if b < 0]
        if hit:
            result.collisions.setdefault(m, []).extend(hit)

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


class _Budgets:
    """Each active pair's anchor sample and bound, and the samples where bounds run out.

    ``lanes[c][k]`` is the travel of motion column ``c`` from the first sample to sample ``k``
    (non-decreasing); pair ``i`` bounded by ``b`` at sample ``m`` is due again at the first
    sample ``k`` with ``lanes[c][k] - lanes[c][m] >= b`` (never when none), at ``m + 1`` when
    ``b <= 0`` (colliding or touching).
    """

    def __init__(self, travel: np.ndarray, column: np.ndarray, pairs: list[int]):
        self.lanes = travel.T.tolist()
        self.column = column.tolist()
        self.pairs = pairs
        self.n = len(travel) - 1
        self.anchor = [0] * len(pairs)
        self.bound = [0.0] * len(pairs)
        self.due: list[list[int]] = [[] for _ in range(self.n + 2)]

    def settle(self, i: int, m: int, bound: float) -> None:
        """Anchor pair ``i`` at sample ``m`` with ``bound``; queue it where the bound runs out."""
        self.anchor[i], self.bound[i] = m, bound
        if m >= self.n:
            return
        if bound <= 0.0:
            self.due[m + 1].append(i)
            return
        lane = self.lanes[self.column[i]]
        k = bisect_left(lane, lane[m] + bound, m + 1)
        if k <= self.n:
            self.due[k].append(i)


def differences(model, qs: np.ndarray) -> np.ndarray:
    """``difference(q_k, q_{k+1})`` of successive samples ((n, nv))."""
    if len(qs) < 2:
        return np.zeros((0, model.nv))
    return np.array([pin.difference(model, qs[k], qs[k + 1]) for k in range(len(qs) - 1)])
