"""A lower bound on the executed duration of any trajectory through a plan's junctions.

What bounds "timed across pieces" against "every piece rest to rest": the robot must be at
rest where :func:`~taskc.plan.trajectory.must_stop` says (gripper actions, contact changes)
and at the plan's ends, and it must pass through the junction configurations (they lie in
their states: pregrasp, preplacement, ...), in order. Between two stops, take one robot joint
``i`` with box limits ``|x_dot| <= V_i``, ``|x_ddot| <= A_i`` and its values ``x_0, ..., x_n``
at the junctions in between. Where the sequence turns back (``x_k`` a local extremum), the
joint's velocity changes sign, so it is zero at some instant at or beyond ``x_k``: the joint
moves from rest to rest over at least each monotone run ``d`` between two turning values, which
takes at least the 1-D time-optimal ``T(d) = 2 sqrt(d / A)`` (``d < V^2 / A``) or
``d / V + V / A``. The run sum, maximized over the joints and summed over the stretches
between stops, is a lower bound on the duration of *any* trajectory that keeps the stops and
the junction configurations, whatever its path between them and however it is timed.

Only 1-DoF joints with finite limits count (a free-flyer's twist is not a coordinate: leaving
it out keeps the bound valid, only looser). Pieces' own knots inside a segment are not used:
they come from the search and another path could avoid them.
"""

from __future__ import annotations

import math

import numpy as np

from taskc.plan.trajectory import must_stop


def rest_to_rest_1d(distance: float, vmax: float, amax: float) -> float:
    """Time-optimal rest-to-rest time over ``distance`` under ``|v| <= vmax``, ``|a| <= amax``."""
    if distance <= 0.0:
        return 0.0
    if distance < vmax * vmax / amax:
        return 2.0 * math.sqrt(distance / amax)
    return distance / vmax + vmax / amax


def monotone_runs(values: np.ndarray) -> list[float]:
    """Lengths of the monotone runs of ``values`` between its turning values (ends included)."""
    runs: list[float] = []
    run, direction = 0.0, 0.0
    for step in np.diff(np.asarray(values, dtype=float)):
        if step == 0.0:
            continue
        if direction * step < 0.0:  # turns back: the joint was at rest at the extremum
            runs.append(run)
            run = 0.0
        direction = math.copysign(1.0, step)
        run += abs(step)
    runs.append(run)
    return runs


def stretch_bound(xs: np.ndarray, vmax: np.ndarray, amax: np.ndarray) -> float:
    """Lower bound on the duration of a rest-to-rest motion through the rows of ``xs`` (one
    column per coordinate, limits ``vmax``/``amax`` per column): the slowest joint's runs."""
    worst = 0.0
    for i in range(xs.shape[1]):
        worst = max(worst, sum(rest_to_rest_1d(d, vmax[i], amax[i]) for d in monotone_runs(xs[:, i])))
    return worst


def duration_lower_bound(model, segments, vmax: np.ndarray, amax: np.ndarray) -> float:
    """The bound of the module docstring for a plan's ``segments`` (each with ``kind`` and
    stored ``q``: its first and last samples are the junctions), limits over ``v``."""
    columns = [(int(model.idx_qs[j]), int(model.idx_vs[j])) for j in range(1, model.njoints)
               if model.nqs[j] == 1 and model.nvs[j] == 1 and math.isfinite(vmax[model.idx_vs[j]])
               and math.isfinite(amax[model.idx_vs[j]])]
    if not columns or not segments:
        return 0.0
    q_index = [c[0] for c in columns]
    v_index = [c[1] for c in columns]
    limits_v, limits_a = vmax[v_index], amax[v_index]
    total = 0.0
    stretch = [np.asarray(segments[0].q[0])[q_index]]
    for k, segment in enumerate(segments):
        stretch.append(np.asarray(segment.q[-1])[q_index])
        last = k == len(segments) - 1
        if last or must_stop(segment.kind, segments[k + 1].kind):
            total += stretch_bound(np.array(stretch), limits_v, limits_a)
            stretch = [stretch[-1]]
    return total
