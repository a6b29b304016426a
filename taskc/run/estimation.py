"""State estimation (paper V-b): encoders and tag poses -> a measured configuration, its graph state.

Every control tick :meth:`Estimator.update` builds the *measured configuration*
``q_measured`` (world layout, :attr:`taskc.world.World.q_names`):

* robot joints: the encoders plus the robot's estimated calibration offsets ``δ̂`` (below;
  zero for a robot whose camera has seen no environment tag);
* an object whose tag was seen: ``T_world_object = T_world_camera(q_img) · T_camera_tag ·
  T_object_tag⁻¹``, where ``T_camera_tag`` is the detection, ``T_object_tag`` the tag's placement
  on the object (the spec) and ``T_world_camera(q_img)`` the camera's pose from the corrected
  kinematics *when the image was taken* (a detection that arrives ``latency`` late is not
  attributed to where the arm has moved since);
* an object held and not seen: it moves with its gripper at the last grasp estimate
  ``T_gripper_object`` (measured when last seen, nominal from the plan otherwise);
* an object neither held nor seen: its last estimate.

**Joint calibration** (:mod:`taskc.run.calibration`). A miscalibrated arm's kinematics put its
frames a centimetre from where they are. Each image in which a robot's camera sees an
environment tag (its world pose is in the spec) is one measurement of that camera's true pose,
``T_world_envtag · T_camera_envtag⁻¹``; an extended Kalman filter per robot folds them into an
estimate of the joint offsets, and the corrected joints ``encoders + δ̂`` are what the
estimate publishes (:attr:`Estimate.calibration`) and what the controller's models are set to
(:mod:`taskc.run.control`). A detection that carries its covariance (rendered vision) weighs its
image by it: the image's noise is the filter's ``R`` plus that covariance carried to the camera
pose (:func:`_camera_noise`), so a far view's centimetres of camera position count as such;
the oracle's carry none. A relative pose measured through one camera (a grasp servoed by the
wrist camera, eq. 7) does not depend on the correction; a put servoed on the table's tags
measures the object against the table through the image, and the posture-tracked segments in
between follow the plan with the corrected joints instead of the miscalibrated ones.

Then, every ``projection_period_s`` (and when the supervisor asks, at segment entry and
end), the measured configuration is projected (Newton, :class:`taskc.graph.projector.Projector`)
onto the constraints of each *candidate* state (the current segment's source and target
states); the state whose projection lies closest to ``q_measured`` (norm of
``pin.difference``) is kept and published with the projected configuration ``q``.
The controller reads ``q_measured`` (visual-servoing tasks take measured relative poses);
the supervisor reads ``state`` and ``q`` (where in the graph the run is).

With ``use_vision=False`` (``taskc run --no-vs``) no detection is used at all: objects are
where the model says, moving with their grippers: the open-loop baseline.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from taskc.graph.projector import Projector
from taskc.run.calibration import CalibrationSettings, JointCalibration, revolute_joints
from taskc.world import World


@dataclass(frozen=True)
class Estimate:
    """What the estimator publishes at time ``t`` (s).

    ``q_measured``: encoders + latest object poses; ``q``: its projection on ``state``'s
    constraints; ``distance``: ``|q ⊖ q_measured|``; ``seen``: objects measured by vision
    in this update; ``age_s``: per object, time since it was last seen (inf: never);
    ``calibration``: per robot, its estimated joint offsets ``{joint: δ̂}`` (URDF joint names;
    a robot whose camera has seen no environment tag is absent), already added to the robot's
    joints in ``q_measured`` and ``q``.
    """

    t: float
    q_measured: np.ndarray
    q: np.ndarray
    state: str
    distance: float
    seen: tuple[str, ...] = ()
    age_s: dict[str, float] = field(default_factory=dict)
    calibration: dict[str, dict[str, float]] = field(default_factory=dict)


@dataclass(frozen=True)
class _TagOwner:
    """A tag frame rigid with an object (``object``) or with the environment (``object is None``)."""

    frame_id: int
    object: str | None
    T_owner_tag: pin.SE3  # tag in the object frame (objects) or in the world (environment)


class Estimator:
    """Measured configuration and graph state from encoders and tag detections (module docstring)."""

    #: Encoder history kept to place the camera where it was when an image was taken (s).
    history_s: float = 1.0

    def __init__(self, world: World, graph, encoder_q_index: np.ndarray, *, use_vision: bool = True,
                 projection_period_s: float = 0.05, threshold: float | None = None,
                 calibration: CalibrationSettings | None = None):
        self.world = world
        self.graph = graph
        self.use_vision = use_vision
        self.projection_period_s = projection_period_s
        self.scratch = world.new_data()
        self.projector = Projector(world, threshold or world.spec.planner.error_threshold,
                                   keep_margin=False)  # a measurement, not a plan: the model's limits
        self.encoder_q_index = np.asarray(encoder_q_index, dtype=int)
        self.owners = self._tag_owners()
        self.q_measured = world.initial_configuration()
        self.last_seen: dict[str, float] = {}
        self.held: dict[str, tuple[str, pin.SE3]] = {}  # object -> (gripper, T_gripper_object)
        self.state = graph.initial_state
        self.q_projected = self.q_measured.copy()
        self.distance = 0.0
        self._last_projection_t = -np.inf
        self.calibration_settings = calibration or CalibrationSettings()
        self.calibrations: dict[str, JointCalibration] = {}  # robot -> its filter, from its first sighting
        self._history: deque[tuple[float, np.ndarray]] = deque()  # (t, encoders)

    def _tag_owners(self) -> dict[int, _TagOwner]:
        model, data = self.world.model, self.scratch.data
        q = self.world.initial_configuration()
        pin.framesForwardKinematics(model, data, q)
        owners: dict[int, _TagOwner] = {}
        for frame_id, frame in enumerate(model.frames):
            name = frame.name
            if "/tag" not in name:
                continue
            owner, _, suffix = name.rpartition("/tag")
            if not suffix.isdigit():
                continue
            tag_id = int(suffix)
            if owner in self.world.objects:
                T_owner = data.oMf[self.world.objects[owner].frame_id]
                owners[tag_id] = _TagOwner(frame_id, owner, T_owner.actInv(data.oMf[frame_id]))
            elif owner.startswith("env/"):  # env/<obstacle>/tag<id>
                owners[tag_id] = _TagOwner(frame_id, None, pin.SE3(data.oMf[frame_id]))
        return owners

    # ---------------------------------------------------------------- belief

    def reset(self, q_belief: np.ndarray, state: str) -> None:
        """Start from the model's belief ``q_belief`` (the plan's first configuration) in ``state``."""
        self.q_measured = np.array(q_belief, dtype=float)
        self.q_projected = self.q_measured.copy()
        self.state = state
        self.held.clear()
        self.last_seen.clear()
        self._last_projection_t = -np.inf
        self.calibrations.clear()
        self._history.clear()

    def grasped(self, obj: str, gripper: str) -> None:
        """The supervisor closed ``gripper`` on ``obj``: from now on it moves with it (grasp as estimated now)."""
        self.held[obj] = (gripper, self._gripper_pose(gripper).actInv(self.world.object_pose(self.q_measured, obj)))

    def released(self, obj: str) -> None:
        self.held.pop(obj, None)

    def grasp_of(self, obj: str) -> pin.SE3 | None:
        """The current estimate of ``T_gripper_object`` of a held object (None when not held)."""
        held = self.held.get(obj)
        return None if held is None else held[1]

    def _gripper_pose(self, gripper: str) -> pin.SE3:
        model, data = self.world.model, self.scratch.data
        pin.framesForwardKinematics(model, data, self.q_measured)
        return pin.SE3(data.oMf[self.world.grippers[gripper].frame_id])

    def _corrected(self, q: np.ndarray) -> None:
        """Add every robot's offset estimate to its joints of ``q`` (in place)."""
        for calibration in self.calibrations.values():
            calibration.apply(q)

    # ---------------------------------------------------------------- update

    def update(self, t: float, encoders: np.ndarray, observations: Iterable, candidates: Sequence[str],
               project: bool = False) -> Estimate:
        """One estimation step at time ``t``.

        ``encoders``: robot joint positions, at ``encoder_q_index`` in ``q`` (the
        simulation's :attr:`~taskc.run.sim.Simulation.q_index`); ``observations``: tag detections
        (``camera``, ``tag_id``, ``T_camera_tag``) that arrived since the last call;
        ``candidates``: the graph states the run may be in; ``project``: project now, whatever
        the time since the last projection (segment entry and end).
        """
        world = self.world
        q = self.q_measured
        self._remember(t, encoders)
        seen = self._apply_observations(t, q, list(observations)) if self.use_vision else ()
        q[self.encoder_q_index] = encoders
        self._corrected(q)
        self._move_held(q)
        if project or t - self._last_projection_t >= self.projection_period_s:
            self._project(q, candidates)
            self._last_projection_t = t
        ages = {name: t - self.last_seen[name] if name in self.last_seen else np.inf for name in world.objects}
        return Estimate(t, q.copy(), self.q_projected.copy(), self.state, self.distance, seen, ages,
                        {robot: c.by_joint() for robot, c in self.calibrations.items()})

    def _remember(self, t: float, encoders: np.ndarray) -> None:
        history = self._history
        history.append((t, np.array(encoders, dtype=float)))
        while len(history) > 1 and history[0][0] < t - self.history_s:
            history.popleft()

    def _encoders_at(self, t: float) -> np.ndarray:
        """The encoders of the last update at or before ``t`` (the oldest kept if none)."""
        chosen = self._history[0][1]
        for stamp, encoders in self._history:
            if stamp > t + 1e-9:
                break
            chosen = encoders
        return chosen

    def _move_held(self, q: np.ndarray) -> None:
        """Held objects at ``T_world_gripper(q) · T_gripper_object`` (latest grasp estimates)."""
        world, data = self.world, self.scratch.data
        pin.framesForwardKinematics(world.model, data, q)
        for obj, (gripper, T_gripper_object) in self.held.items():
            world.set_object_pose(q, obj, data.oMf[world.grippers[gripper].frame_id] * T_gripper_object)

    def _apply_observations(self, t: float, q: np.ndarray, observations: list) -> tuple[str, ...]:
        """Fold the detections into the calibrations, the object poses and the grasp estimates.

        Detections are grouped by image (camera, time taken); each image is evaluated at the
        encoders of that time: its environment tags update the robot's calibration, then its
        object tags give ``T_world_object`` (module docstring) with the corrected kinematics and,
        for a held object, the grasp ``T_gripper_object = T_world_gripper(q_img)⁻¹ · T_world_object``.
        """
        images: dict[tuple[str, float], list] = {}
        for observation in observations:
            if observation.tag_id in self.owners:
                images.setdefault((observation.camera, float(observation.t)), []).append(observation)
        if not images:
            return ()
        world, data = self.world, self.scratch.data
        q_image = q.copy()
        seen: dict[str, list[tuple[pin.SE3, pin.SE3]]] = {}  # object -> [(T_world_object, grasp or None)]
        for (camera, taken), items in images.items():
            q_image[self.encoder_q_index] = self._encoders_at(taken)
            self._calibrate(_robot_of(camera), camera, q_image, items)
            self._corrected(q_image)
            pin.framesForwardKinematics(world.model, data, q_image)
            T_world_camera = pin.SE3(data.oMf[world.model.getFrameId(camera)])
            for observation in items:
                owner = self.owners[observation.tag_id]
                if owner.object is None:
                    continue
                pose = T_world_camera * observation.T_camera_tag * owner.T_owner_tag.inverse()
                grasp = None
                if owner.object in self.held:
                    gripper = self.held[owner.object][0]
                    grasp = data.oMf[world.grippers[gripper].frame_id].actInv(pose)
                seen.setdefault(owner.object, []).append((pose, grasp))
        for obj, measured in seen.items():
            pose = _mean_pose([m[0] for m in measured])
            world.set_object_pose(q, obj, pose)
            self.last_seen[obj] = t
            if obj in self.held:
                self.held[obj] = (self.held[obj][0], _mean_pose([m[1] for m in measured]))
        return tuple(sorted(seen))

    def _calibrate(self, robot: str, camera: str, q_raw: np.ndarray, items: list) -> None:
        """One calibration step of ``robot`` from the environment tags of an image (module docstring)."""
        env = [o for o in items if self.owners[o.tag_id].object is None]
        cameras = [self.owners[o.tag_id].T_owner_tag * o.T_camera_tag.inverse() for o in env]
        if not cameras:
            return
        measured = _mean_pose(cameras)
        calibration = self.calibrations.get(robot)
        if calibration is None:
            names, q_index, v_index = revolute_joints(self.world.model, robot)
            calibration = self.calibrations[robot] = JointCalibration(names, q_index, v_index,
                                                                      self.calibration_settings)
        calibration.update(self.world.model, self.scratch.data, q_raw, self.world.model.getFrameId(camera),
                           measured, _camera_noise(env, measured))

    def _project(self, q: np.ndarray, candidates: Sequence[str]) -> None:
        """Keep the candidate state whose projection of ``q`` is closest (a state ``q`` satisfies: distance 0)."""
        best = None
        for name in dict.fromkeys(candidates):
            state = self.graph.states.get(name)
            if state is None:
                continue
            if state.residual(q) < self.projector.threshold:
                self.distance, self.state, self.q_projected = 0.0, name, q.copy()
                return
            result = self.projector.project(q, state.constraints)
            if not result.success:
                continue
            distance = float(np.linalg.norm(pin.difference(self.world.model, q, result.q)))
            if best is None or distance < best[0]:
                best = (distance, name, result.q)
        if best is not None:
            self.distance, self.state, self.q_projected = best[0], best[1], best[2]


def _camera_noise(observations: list, T_world_camera: pin.SE3) -> np.ndarray | None:
    """The detectors' own covariance of an image's camera pose, in the calibration's ``z`` axes
    (world): ``B Σ̄ Bᵀ``, ``B = diag(R_wc, R_wc)``, ``Σ̄`` the mean of the tags' covariances
    (:mod:`taskc.run.calibration`); None unless every observation carries one (the oracle's
    carry none). The mean, not the information sum: tags of one body seen in one image were
    solved together (:mod:`taskc.run.vision`) and carry the same pose and covariance, and for
    separate ones it errs on the side of caution."""
    covariances = [o.covariance for o in observations]
    if any(c is None for c in covariances):
        return None
    B = np.kron(np.eye(2), T_world_camera.rotation)
    return B @ np.mean(covariances, axis=0) @ B.T


def _robot_of(frame: str) -> str:
    """The robot of a camera or gripper frame ``"<robot>/<name>"``."""
    return frame.split("/", 1)[0]


def _mean_pose(poses: list[pin.SE3]) -> pin.SE3:
    """Mean of nearby poses: translation average, rotation ``R0 · exp(mean log(R0ᵀ Ri))``."""
    if len(poses) == 1:
        return poses[0]
    R0 = poses[0].rotation
    omega = np.mean([pin.log3(R0.T @ p.rotation) for p in poses], axis=0)
    return pin.SE3(R0 @ pin.exp3(omega), np.mean([p.translation for p in poses], axis=0))
