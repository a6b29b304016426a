"""Online joint calibration from environment tags: an extended Kalman filter on the joint offsets.

A robot whose encoders read ``q`` is at ``q + δ`` (a calibration error, constant in time). When
one of its cameras sees an environment tag (its world pose is in the spec), the image gives
the camera's true pose ``T_meas = T_world_tag · T_camera_tag⁻¹``; the kinematics predict
``T_pred = FK_camera(q_img + δ̂)``. The measurement is the error at the camera, world axes:

    z = [p_meas − p_pred ; log3(R_meas · R_predᵀ)] ≈ J(q_img + δ̂) · (δ − δ̂)

with ``J`` the camera frame's ``LOCAL_WORLD_ALIGNED`` Jacobian restricted to the robot's revolute
joints (6 × n). One EKF step per image, relinearized at the current estimate:

    S = J P Jᵀ + R,  K = P Jᵀ S⁻¹,  δ̂ ← δ̂ + K z,  P ← (I − K J) P (I − K J)ᵀ + K R Kᵀ + Q

Prior ``δ ~ N(0, σ0² I)``; ``R = diag(σ_p² I3, σ_θ² I3)``, one image's camera-pose error (the tag's
noise and its lever arm); ``Q = σ_q² I`` keeps the filter able to follow a slowly varying error.
An image whose ``zᵀ S⁻¹ z`` exceeds the gate (χ²₆ at 99.9 %) is rejected (a misdetection).

A detection that says how uncertain it is (rendered vision: the PnP's covariance ``Σ`` of
``ξ = (v, ω)`` in ``T_camera_tag = exp(ξ) · T_true``, camera axes; :mod:`taskc.run.vision`) adds
it to ``R`` for its image: the measured camera pose is ``T_world_tag · T_camera_tag⁻¹ =
T_world_camera · exp(-ξ)``, so ``z ≈ -diag(R_wc, R_wc) ξ`` and the image's noise is
``R + B Σ Bᵀ``, ``B = diag(R_wc, R_wc)``. A 4 cm tag 0.6 m away measures its tilt to degrees,
hence the camera's position to centimetres; taken at the fixed ``R`` (4 mm), the first such
image of a run (box flip trials 1 and 3: 38-41 mm off) pulled the offsets up to 49-64 mrad wrong and
the gate then rejected every good image after it. The oracle's observations carry no
covariance: ``R`` alone, as before.

One image constrains 6 of the n offsets; what it leaves unobserved stays at the prior (0), so
the corrected kinematics are exact where the arm has seen the environment and degrade towards
the uncorrected ones elsewhere. A relative pose measured through one camera (eq. 7) does not
depend on δ̂ at all; what the correction buys is the frames the camera does not see at that
moment: the gripper (for a grasp's estimate), the arm along a posture-tracked segment.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

#: χ²(6) at 99.9 %: innovations beyond it are rejected.
GATE = 22.46


@dataclass(frozen=True)
class CalibrationSettings:
    """Noise model of the filter (module docstring)."""

    prior_rad: float = 0.02  # σ0: the offsets expected of an uncalibrated arm
    position_m: float = 0.004  # σ_p
    angle_rad: float = float(np.radians(1.5))  # σ_θ
    drift_rad: float = 1e-4  # σ_q per image


class JointCalibration:
    """The offset estimate ``δ̂`` of one robot's revolute joints and its covariance ``P``.

    ``q_index`` / ``v_index``: where those joints are in the world's ``q`` and ``v``; ``names``:
    their URDF names (as the controller's PlaCo model calls them).
    """

    def __init__(self, names: list[str], q_index: np.ndarray, v_index: np.ndarray,
                 settings: CalibrationSettings | None = None):
        self.settings = settings or CalibrationSettings()
        self.names = list(names)
        self.q_index = np.asarray(q_index, dtype=int)
        self.v_index = np.asarray(v_index, dtype=int)
        n = len(self.names)
        self.offsets = np.zeros(n)
        self.covariance = np.eye(n) * self.settings.prior_rad ** 2
        s = self.settings
        self._R = np.diag([s.position_m ** 2] * 3 + [s.angle_rad ** 2] * 3)
        self.updates = 0
        self.rejected = 0

    def apply(self, q: np.ndarray) -> None:
        """Add the offset estimate to the robot's joints of the world configuration ``q`` (in place)."""
        q[self.q_index] += self.offsets

    def by_joint(self) -> dict[str, float]:
        return {name: float(v) for name, v in zip(self.names, self.offsets, strict=True)}

    def update(self, model: pin.Model, data: pin.Data, q_raw: np.ndarray, frame_id: int,
               T_measured: pin.SE3, extra_noise: np.ndarray | None = None) -> bool:
        """One EKF step: frame ``frame_id`` (a camera of this robot) seen at ``T_measured``.

        ``q_raw``: the world configuration at the image's time with the robot's joints at their
        encoders (no correction). ``extra_noise``: a 6 x 6 covariance in the axes of ``z`` added to
        ``R`` for this image (what the detector knows of its own error; module docstring).
        Returns False when the image was rejected by the gate.
        """
        q = np.array(q_raw, dtype=float)
        self.apply(q)
        J = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)[:, self.v_index]
        pin.updateFramePlacement(model, data, frame_id)
        predicted = data.oMf[frame_id]
        z = np.concatenate([T_measured.translation - predicted.translation,
                            pin.log3(T_measured.rotation @ predicted.rotation.T)])
        P = self.covariance
        R = self._R if extra_noise is None else self._R + extra_noise
        S = J @ P @ J.T + R
        S_inv_z = np.linalg.solve(S, z)
        if float(z @ S_inv_z) > GATE:
            self.rejected += 1
            return False
        K = P @ J.T @ np.linalg.inv(S)
        self.offsets = self.offsets + K @ z
        A = np.eye(len(self.offsets)) - K @ J
        self.covariance = A @ P @ A.T + K @ R @ K.T + np.eye(len(self.offsets)) * self.settings.drift_rad ** 2
        self.updates += 1
        return True


def revolute_joints(model: pin.Model, robot: str) -> tuple[list[str], np.ndarray, np.ndarray]:
    """The robot's one-coordinate revolute joints (``"<robot>/<joint>"`` in the world model):
    URDF names, q indices, v indices."""
    names, qs, vs = [], [], []
    prefix = f"{robot}/"
    for joint_id in range(1, model.njoints):
        name = model.names[joint_id]
        joint = model.joints[joint_id]
        if not name.startswith(prefix) or joint.nq != 1 or not joint.shortname().startswith("JointModelR"):
            continue
        names.append(name[len(prefix):])
        qs.append(model.idx_qs[joint_id])
        vs.append(model.idx_vs[joint_id])
    return names, np.array(qs, dtype=int), np.array(vs, dtype=int)
