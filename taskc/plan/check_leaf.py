"""The plan checker's leaf test of each stored sample: the constraint stack's residual and the
objects' drifts (``taskc check``).

For a segment on a leaf with constraint stack ``(c_i, rhs_i)`` (the transition's path
constraints and its leaf constraints with the right-hand side of the segment's first sample
``q_0``), a sample ``q`` is on the leaf when ``|| (c_i(q) - rhs_i)_i || < threshold``
(:func:`taskc.graph.tolerances.satisfied`), and each object is where the leaf keeps it:
``|log6(T_0^-1 T)|`` below the threshold, ``T`` the object's pose in its gripper (grasped) or
in the world (not grasped), ``T_0`` the same at ``q_0``.

A constraint's value depends on ``q`` only through the coordinates of the joints that carry
its frames (the frames' parent joints and their ancestors): when those coordinates are the
same floats as at a sample already evaluated, the error is the one computed there, bit for
bit (forward kinematics is a deterministic function of them). Objects in placement keep
their coordinates bit for bit along a planner's leaf, so on a transit segment no sample
needs kinematics; on a transport segment only the grasp does. A constraint whose frames
are not known (centre of mass, ...) is evaluated at every sample.

This is the checker's own evaluation (the planner's projector and ``Leaf`` are not used);
what it shares are the constraint definitions and the threshold test.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from taskc.graph.constraints import update_kinematics


def constraint_frames(constraint) -> list[int] | None:
    """The frames a constraint's value reads (None: not known, treat it as reading everything)."""
    if hasattr(constraint, "frame_a") and hasattr(constraint, "frame_b"):
        return [int(constraint.frame_a), int(constraint.frame_b)]
    placement = getattr(constraint, "placement", None)
    if placement is not None:
        return constraint_frames(placement)
    pairs = getattr(constraint, "pairs", None)
    if pairs is not None and all(hasattr(p, "frame_o") and hasattr(p, "frame_e") for p in pairs):
        return [int(f) for p in pairs for f in (p.frame_o, p.frame_e)]
    return None


def frame_support(model: pin.Model, frames: list[int]) -> np.ndarray:
    """The ``q`` indices of every joint carrying one of ``frames`` (their parent joints and
    ancestors)."""
    indices: set[int] = set()
    for frame in frames:
        j = model.frames[frame].parentJoint
        while j != 0:
            indices.update(range(model.idx_qs[j], model.idx_qs[j] + model.nqs[j]))
            j = model.parents[j]
    return np.array(sorted(indices), dtype=int)


class LeafSamples:
    """Residual and drifts of samples on one segment's leaf (see the module docstring)."""

    def __init__(self, world, data: pin.Data, constraints, q0: np.ndarray, grasped: dict[str, str]):
        self.model, self.data = world.model, data
        self.items = []
        for constraint, rhs in constraints:
            frames = constraint_frames(constraint)
            support = None if frames is None else frame_support(self.model, frames)
            self.items.append((constraint, rhs, support, {}))
        self._grasped, self._placed = [], []
        for name, info in world.objects.items():
            if name in grasped:
                frame = world.grippers[grasped[name]].frame_id
                pin.framesForwardKinematics(self.model, data, q0)
                relative = data.oMf[frame].actInv(pin.XYZQUATToSE3(q0[info.q_slice]))
                self._grasped.append((name, frame, relative, info.q_slice))
            else:
                self._placed.append((name, info.q_slice, q0[info.q_slice].copy()))

    def evaluate(self, q: np.ndarray) -> tuple[float, dict[str, float]]:
        """(the stack's error norm, per object ``|log6(T_0^-1 T)|``) at ``q``; an object whose
        coordinates are those of ``q_0`` drifts by 0."""
        total, updated = 0.0, False
        for constraint, rhs, support, cache in self.items:
            key = None if support is None else q.take(support).tobytes()
            squared = None if key is None else cache.get(key)
            if squared is None:
                if not updated:
                    update_kinematics(self.model, self.data, q)
                    updated = True
                e = constraint.difference(constraint.compute(self.data)[0], rhs)
                squared = float(e @ e)
                if key is not None:
                    cache[key] = squared
            total += squared
        drifts = {}
        if self._grasped and not updated:
            pin.framesForwardKinematics(self.model, self.data, q)
        for name, frame, relative, q_slice in self._grasped:
            current = self.data.oMf[frame].actInv(pin.XYZQUATToSE3(q[q_slice]))
            drifts[name] = float(np.linalg.norm(pin.log6(relative.actInv(current)).vector))
        for name, q_slice, value in self._placed:
            current = q[q_slice]
            if np.array_equal(current, value):
                drifts[name] = 0.0
            else:
                moved = pin.XYZQUATToSE3(value).actInv(pin.XYZQUATToSE3(current))
                drifts[name] = float(np.linalg.norm(pin.log6(moved).vector))
        return math.sqrt(total), drifts
