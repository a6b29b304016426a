"""State estimation (paper V-b): encoders and tag poses -> a measured configuration, its graph state.

Every control tick :meth:`Estimator.update` builds the *measured configuration*
``q_measured`` (world layout, :attr:`taskc.world.World.q_names`):

* robot joints: the encoders;
* an object whose tag was seen: ``T_world_object = T_world_camera · T_camera_tag · T_object_tag⁻¹``,
  where ``T_camera_tag`` is the detection, ``T_object_tag`` the tag's placement on the
  object (the spec) and ``T_world_camera`` the camera's pose from the encoders'
  kinematics — or, when an environment tag is seen in the same image, from that tag:
  ``T_world_camera = T_world_envtag · T_camera_envtag⁻¹`` (relative measurement: an error
  of the camera's extrinsics or of the arm's joints cancels, as in eq. 7);
* an object held and not seen: it moves with its gripper at the last grasp estimate
  ``T_gripper_object`` (measured when last seen, nominal from the plan otherwise);
* an object neither held nor seen: its last estimate.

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

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from taskc.graph.projector import Projector
from taskc.world import World


@dataclass(frozen=True)
class Estimate:
    """What the estimator publishes at time ``t`` (s).

    ``q_measured``: encoders + latest object poses; ``q``: its projection on ``state``'s
    constraints; ``distance``: ``|q ⊖ q_measured|``; ``seen``: objects measured by vision
    in this update; ``age_s``: per object, time since it was last seen (inf: never).
    """

    t: float
    q_measured: np.ndarray
    q: np.ndarray
    state: str
    distance: float
    seen: tuple[str, ...] = ()
    age_s: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class _TagOwner:
    """A tag frame rigid with an object (``object``) or with the environment (``object is None``)."""

    frame_id: int
    object: str | None
    T_owner_tag: pin.SE3  # tag in the object frame (objects) or in the world (environment)


class Estimator:
    """Measured configuration and graph state from encoders and tag detections (module docstring)."""

    def __init__(self, world: World, graph, encoder_q_index: np.ndarray, *, use_vision: bool = True,
                 projection_period_s: float = 0.05, threshold: float | None = None):
        self.world = world
        self.graph = graph
        self.use_vision = use_vision
        self.projection_period_s = projection_period_s
        self.scratch = world.new_data()
        self.projector = Projector(world, threshold or world.spec.planner.error_threshold)
        self.encoder_q_index = np.asarray(encoder_q_index, dtype=int)
        self.owners = self._tag_owners()
        self.q_measured = world.initial_configuration()
        self.last_seen: dict[str, float] = {}
        self.held: dict[str, tuple[str, pin.SE3]] = {}  # object -> (gripper, T_gripper_object)
        self.state = graph.initial_state
        self.q_projected = self.q_measured.copy()
        self.distance = 0.0
        self._last_projection_t = -np.inf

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
        q[self.encoder_q_index] = encoders
        model, data = world.model, self.scratch.data
        pin.framesForwardKinematics(model, data, q)
        for obj, (gripper, T_gripper_object) in self.held.items():
            world.set_object_pose(q, obj, data.oMf[world.grippers[gripper].frame_id] * T_gripper_object)
        seen = self._apply_observations(t, q, list(observations)) if self.use_vision else ()
        if project or t - self._last_projection_t >= self.projection_period_s:
            self._project(q, candidates)
            self._last_projection_t = t
        ages = {name: t - self.last_seen[name] if name in self.last_seen else np.inf for name in world.objects}
        return Estimate(t, q.copy(), self.q_projected.copy(), self.state, self.distance, seen, ages)

    def _apply_observations(self, t: float, q: np.ndarray, observations: list) -> tuple[str, ...]:
        if not observations:
            return ()
        world, data = self.world, self.scratch.data
        by_camera: dict[str, list] = {}
        for observation in observations:
            if observation.tag_id in self.owners:
                by_camera.setdefault(observation.camera, []).append(observation)
        seen: dict[str, list[pin.SE3]] = {}
        for camera, items in by_camera.items():
            T_world_camera = self._camera_pose(camera, items, data)
            for observation in items:
                owner = self.owners[observation.tag_id]
                if owner.object is None:
                    continue
                T_world_tag = T_world_camera * observation.T_camera_tag
                seen.setdefault(owner.object, []).append(T_world_tag * owner.T_owner_tag.inverse())
        for obj, poses in seen.items():
            pose = poses[0] if len(poses) == 1 else _mean_pose(poses)
            world.set_object_pose(q, obj, pose)
            self.last_seen[obj] = t
            if obj in self.held:
                gripper = self.held[obj][0]
                self.held[obj] = (gripper, data.oMf[world.grippers[gripper].frame_id].actInv(pose))
        return tuple(sorted(seen))

    def _camera_pose(self, camera: str, observations: list, data) -> pin.SE3:
        """World pose of ``camera``: from an environment tag seen in the same image, else kinematics."""
        for observation in observations:
            owner = self.owners[observation.tag_id]
            if owner.object is None:
                return owner.T_owner_tag * observation.T_camera_tag.inverse()
        return pin.SE3(data.oMf[self.world.model.getFrameId(camera)])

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


def _mean_pose(poses: list[pin.SE3]) -> pin.SE3:
    """Mean of nearby poses: translation average, rotation ``R0 · exp(mean log(R0ᵀ Ri))``."""
    R0 = poses[0].rotation
    omega = np.mean([pin.log3(R0.T @ p.rotation) for p in poses], axis=0)
    return pin.SE3(R0 @ pin.exp3(omega), np.mean([p.translation for p in poses], axis=0))
