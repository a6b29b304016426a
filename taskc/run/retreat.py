"""A release's retreat, started from the grasp the gripper actually holds.

A release regulates the leaving gripper relative to its object: ``T*_gripper_object(t)`` (the
template's ``object_in_gripper``), from the planned grasp at ``t = 0`` to the planned pregrasp at
the end. The grasp actually held differs from the planned one by what the object slipped in the
hand, and, after a change of hands, by what the other hand's servoing moved it: box-flip campaign
trials 6 and 25 opened their fingers 12-18 mm / 9° off the planned grasp. Regulated from the first
tick against the object where the fingers opened (:class:`taskc.run.control.Anchor`), the gripper
closes that error at the task's gain while its open fingers and palm still surround the object;
in those trials it struck the box and knocked it out of the hand holding it (``object_dropped``).

:class:`Retreat` spreads the correction over the segment instead. With ``O`` the object's pose when
the fingers opened, ``T_g`` the gripper's, ``G(t) = T*(t)⁻¹`` (the planned gripper in the object
frame) and ``E₀ = G(0)⁻¹ O⁻¹ T_g`` the grasp error in the gripper frame, the gripper is driven along

    ``G'(t) = G(t) · exp((1 - s(τ)) log E₀)``,  ``s(τ) = 3τ² - 2τ³``,  ``τ = k / (N - 1)``:

it starts where it is (no error at ``t = 0``, zero correction speed), and ends at the planned
pregrasp relative to the object (``s = 1``), the correction made while it backs away. The stacks
regulate ``T_gripper_object`` to ``T*(t)``, so the pose they are given for the object at tick ``k``
is ``A_k = O · T*(k)⁻¹ · exp((1 - s) log E₀) · T*(k)`` (``A_0 = T_g · T*(0)``, ``A_{N-1} = O``),
expressed in the carrier's frame on a change of hands (the object moves with the hand holding it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from taskc.run.control import Anchor


@dataclass(frozen=True)
class Retreat:
    """Per-tick anchors of a release (module docstring): ``released`` is the object where the fingers
    opened, ``references`` the task's ``T*_gripper_object`` per tick (xyzquat rows), ``error`` the
    twist ``log E₀`` (gripper frame)."""

    released: Anchor
    references: np.ndarray
    error: np.ndarray

    @classmethod
    def measured(cls, released: Anchor, references: np.ndarray, T_world_gripper: pin.SE3,
                 T_world_object: pin.SE3) -> Retreat:
        """The retreat of a gripper at ``T_world_gripper`` from ``released`` (at ``T_world_object``)."""
        planned = pin.XYZQUATToSE3(references[0])  # T*(0) = G(0)⁻¹
        held = T_world_object.actInv(T_world_gripper)  # G_m(0)
        return cls(released, np.asarray(references), pin.log6(planned * held).vector)

    def anchor(self, k: int) -> Anchor:
        """The object pose the stacks regulate against at tick ``k`` (held at the last tick after it)."""
        last = len(self.references) - 1
        tick = min(max(k, 0), last)
        tau = tick / last if last > 0 else 1.0
        remaining = 1.0 - (3.0 * tau**2 - 2.0 * tau**3)
        reference = pin.XYZQUATToSE3(self.references[tick])
        shift = reference.inverse() * pin.exp6(pin.Motion(remaining * self.error)) * reference
        return Anchor(self.released.object, self.released.carrier, self.released.T * shift)
