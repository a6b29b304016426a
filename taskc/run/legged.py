"""A legged robot of a bundle standing in PyBullet, its bundle run by its PlaCo stacks (issue 12).

Physics: the robot's base is free; it stands on a ground plane ``z = 0`` by friction
(:data:`LATERAL_FRICTION` and :data:`SPINNING_FRICTION` on every link: without spinning
friction TALOS turns on its soles), with Bullet's friction anchors (``frictionAnchor``: a
contact keeps its first point and its friction holds it there, instead of re-solving
friction from the current point every step); every joint is position-controlled (force
:data:`JOINT_FORCE`) at :data:`PHYSICS_HZ`. Objects and obstacles are the spec's.

Why anchors: two position-controlled legs on the ground are a stiff closed chain whose
internal forces the contact solver leaves undetermined (100-400 N of tangential force on
soles carrying 100-800 N while TALOS shifts its weight). Without anchors the soles crept
under them, 11 and 14 mm in the first 11 s of the box flip and 5-7 cm by the handover; with
anchors 0.1 mm.

Measurement, every control tick: the joint encoders, the base pose (PyBullet's own: a
perfect floating-base estimator, standing in for an IMU with leg odometry) and the objects'
poses from the :class:`~taskc.run.estimation.Estimator` (the runtime's, through its public
API): the robot's camera sees the spec's tags with :class:`~taskc.run.vision.OracleVision`
at its rate (true poses of the tags it could see: in the image, facing it, large enough,
not occluded); a held object unseen follows its gripper at its last measured grasp. With
``vision="none"`` (``taskc run --no-vs``) no detection is used: objects where the model says.

Control: the segment's :class:`~taskc.run.placo_stack.SegmentStack` (its balance tasks hold
the feet and the CoM). PlaCo's robot is set to the measured state (encoders, base pose) at
segment START, then runs on its own state through the segment; every tick the measured
objects are placed in it (the relative-pose tasks close the loop on them: visual servoing
where the bundle says ``vision``), one QP is solved, and the joints it returns, with their
finite-difference velocities, are the motor targets. Why not re-set PlaCo to the encoders
every tick, as the fixed-base runtime does: PyBullet's position motors realise about half
of a 2 ms step within the tick, and a relative-pose task with gain 20/s closed on those
lagging encoders left the hand ``v / (gain · α)`` behind a moving reference (6.5 mm in the
TALOS grasp at 0.12 m/s); on PlaCo's own state the lag stays in the motors (0.1 mm at the
grasp's end). The soles are hard frame tasks where they stand at segment start.

Grasps are fixed constraints (``taskc run --grasp fixed``'s model): made when a segment
ends with a ``close`` gripper action on a grasp, removed when a segment starts with
``open``; while an object is welded its contacts with the robot are off (fingers closing on
it would push it out of the weld); the fingers are driven to their spec values with
:data:`FINGER_FORCE`.

Fall: the base more than :data:`FALL_DROP` below its planned height, or its vertical axis more
than :data:`FALL_TILT` from the planned one (both at the same tick), ends the run as a failure
naming the cause and the time. Against the plan, not against upright: a plan may lean the pelvis
itself (TALOS seed 5 tilts it 0.61 rad, the torso leaning back over it), which is no fall.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
import pybullet

from taskc.control.bundle import Bundle, load_bundle
from taskc.run.estimation import Estimator
from taskc.run.placo_stack import SegmentStack, build_placo_robot, pose_error
from taskc.run.replay import world_pose_function
from taskc.run.sim_bodies import (
    LoadedBody,
    SimulationError,
    frame_anchors,
    inertial_offset,
    link_indices,
    load_object,
    load_obstacle,
    load_urdf,
    place_root,
    root_pose,
    se3_from_bullet,
)
from taskc.run.vision import OracleVision
from taskc.spec.resolve import resolve_path
from taskc.world import World, build_world
from taskc.world.build import se3_from_pose

PHYSICS_HZ = 1000.0
JOINT_FORCE = 300.0  # N·m
FINGER_FORCE = 5.0  # N·m
POSITION_GAIN, VELOCITY_GAIN = 0.5, 1.0  # PyBullet's position-control gains (stiff: a sagging hip tips TALOS)
LATERAL_FRICTION = 1.0
SPINNING_FRICTION = 0.01
FALL_DROP = 0.25  # m below the planned base height
FALL_TILT = 0.5  # rad between the base's vertical axis and the planned one
#: A run succeeds when it did not fall and every object ends this close to its goal (issue 12's bound).
GOAL_POSITION_TOLERANCE, GOAL_ANGLE_TOLERANCE = 0.01, float(np.radians(5.0))


@dataclass
class Fall:
    """Why a run stopped early (a fall, or a controller that could not hold its hard tasks) and when."""

    t: float
    cause: str


@dataclass
class LeggedRunReport:
    """What a legged run did: the fall if any, the objects' final errors, per-segment tracking."""

    success: bool
    fall: Fall | None
    object_errors: dict[str, tuple[float, float]]  # object -> (position m, angle rad) from its goal
    segments: list[dict] = field(default_factory=list)
    base_drift_m: float = 0.0  # horizontal drift of the base from the plan at the end
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    vision: str = "oracle"
    #: the first relative-pose segment and the first visual-servoing one: per tick, the time in the
    #: segment, the worst task's error as measured (position m, orientation rad) and as it truly is
    first_relative: dict = field(default_factory=dict)
    first_vs: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {"success": self.success, "fall": None if self.fall is None else vars(self.fall),
                "object_errors": {k: {"position_m": p, "angle_rad": a} for k, (p, a) in self.object_errors.items()},
                "segments": self.segments, "base_drift_m": self.base_drift_m, "sim_time_s": self.sim_time_s,
                "wall_time_s": self.wall_time_s, "vision": self.vision,
                "vs_segments": [s["index"] for s in self.segments if s["measurement"] == "vision"],
                "first_vs": _summary(self.first_vs)}


def _summary(series: dict) -> dict | None:
    """A recorded segment without its per-tick series (the report's summary of it)."""
    if not series:
        return None
    return {key: value for key, value in series.items() if not isinstance(value, list)}


class LeggedSimulation:
    """The spec's scene in PyBullet with one legged robot free on the ground (module docstring)."""

    def __init__(self, world: World, robot: str):
        self.world = world
        self.robot = robot
        self.client = pybullet.connect(pybullet.DIRECT)
        pybullet.setGravity(0, 0, -9.81, physicsClientId=self.client)
        pybullet.setPhysicsEngineParameter(fixedTimeStep=1.0 / PHYSICS_HZ, numSubSteps=0,
                                           deterministicOverlappingPairs=1, physicsClientId=self.client)
        plane = pybullet.createCollisionShape(pybullet.GEOM_PLANE, physicsClientId=self.client)
        self.ground = pybullet.createMultiBody(0, plane, physicsClientId=self.client)
        spec, base_dir = world.spec, world.document.base_dir
        description = next(r for r in spec.robots if r.name == robot)
        path = resolve_path(description.urdf, base_dir, description.package_dirs, "URDF")
        body = load_urdf(self.client, path, base_dir, description.package_dirs, fixed=False)
        self.body = LoadedBody(body, inertial_offset(self.client, body), link_indices(self.client, body))
        self.bodies = {obj.name: load_object(self.client, obj, base_dir) for obj in spec.objects}
        obstacles = {f"env/{o.name}": load_obstacle(self.client, o, base_dir) for o in spec.environment.obstacles}
        #: where each world-model frame sits in PyBullet (cameras and tags for the vision)
        self.anchors = frame_anchors(world, {robot: self.body, **self.bodies, **obstacles})
        self._loaded = {loaded.body: loaded for loaded in [self.body, *self.bodies.values(), *obstacles.values()]}
        self.steps = 0
        for link in [-1, *range(pybullet.getNumJoints(body, physicsClientId=self.client))]:
            pybullet.changeDynamics(body, link, lateralFriction=LATERAL_FRICTION, spinningFriction=SPINNING_FRICTION,
                                    frictionAnchor=1, physicsClientId=self.client)
        names = {pybullet.getJointInfo(body, i, physicsClientId=self.client)[1].decode(): i
                 for i in range(pybullet.getNumJoints(body, physicsClientId=self.client))}
        self.joints = list(world.robot_joint_names[robot])
        self.indices = [names[j] for j in self.joints]
        self.q_index = world.robot_q[robot]
        self.base_slice = world.bases[robot].q_slice
        self.targets = np.zeros(len(self.joints))
        fingers = {j.joint for g in description.grippers for j in g.joints}
        self.forces = np.array([FINGER_FORCE if j in fingers else JOINT_FORCE for j in self.joints])
        self.constraints: dict[str, tuple[str, int]] = {}  # gripper -> (object, constraint id)

    def reset(self, q: np.ndarray) -> None:
        """Robot, base and objects at the world configuration ``q``, at rest, motors holding it."""
        place_root(self.client, self.body, pin.XYZQUATToSE3(q[self.base_slice]))
        for index, value in zip(self.indices, q[self.q_index], strict=True):
            pybullet.resetJointState(self.body.body, index, float(value), 0.0, physicsClientId=self.client)
        for name, info in self.world.objects.items():
            place_root(self.client, self.bodies[name], pin.XYZQUATToSE3(q[info.q_slice]))
        self.command(q[self.q_index], np.zeros(len(self.joints)))

    def command(self, positions: np.ndarray, velocities: np.ndarray) -> None:
        self.targets = np.asarray(positions, dtype=float).copy()
        pybullet.setJointMotorControlArray(
            self.body.body, self.indices, pybullet.POSITION_CONTROL, targetPositions=self.targets.tolist(),
            targetVelocities=np.asarray(velocities, dtype=float).tolist(), forces=self.forces.tolist(),
            positionGains=[POSITION_GAIN] * len(self.indices), velocityGains=[VELOCITY_GAIN] * len(self.indices),
            physicsClientId=self.client)

    def set_targets(self, values: dict[str, float]) -> None:
        """Motor targets of some joints by name (the fingers), the others unchanged."""
        for joint, value in values.items():
            self.targets[self.joints.index(joint)] = value
        self.command(self.targets, np.zeros(len(self.joints)))

    def step(self, count: int) -> None:
        for _ in range(count):
            pybullet.stepSimulation(physicsClientId=self.client)
        self.steps += count

    @property
    def time(self) -> float:
        """Simulated time since the simulation was built (s)."""
        return self.steps / PHYSICS_HZ

    def frame_pose(self, name: str) -> pin.SE3:
        """True ``T_world_frame`` of a world-model frame (camera, tag, gripper, ...): what the vision sees."""
        anchor = self.anchors.get(name)
        if anchor is None:
            raise SimulationError(f"frame `{name}` is not a frame of the simulated scene")
        if anchor.body is None:
            return anchor.T_link_frame
        if anchor.link >= 0:
            state = pybullet.getLinkState(anchor.body, anchor.link, computeForwardKinematics=1,
                                          physicsClientId=self.client)
            return se3_from_bullet(state[4], state[5]) * anchor.T_link_frame
        return root_pose(self.client, self._loaded[anchor.body]) * anchor.T_link_frame

    def base_pose(self) -> pin.SE3:
        return root_pose(self.client, self.body)

    def robot_link_pose(self, link: str) -> pin.SE3:
        """World pose of the URDF frame of ``link`` (a sole: where the foot stands)."""
        index = self.body.links[link]
        if index < 0:
            return self.base_pose()
        state = pybullet.getLinkState(self.body.body, index, computeForwardKinematics=1,
                                      physicsClientId=self.client)
        return se3_from_bullet(state[4], state[5])

    def measure(self) -> np.ndarray:
        """The world configuration: encoders, the base pose, the objects' poses."""
        q = self.world.initial_configuration()
        states = pybullet.getJointStates(self.body.body, self.indices, physicsClientId=self.client)
        q[self.q_index] = [s[0] for s in states]
        q[self.base_slice] = pin.SE3ToXYZQUAT(self.base_pose())
        for name, info in self.world.objects.items():
            position, orientation = pybullet.getBasePositionAndOrientation(self.bodies[name].body,
                                                                           physicsClientId=self.client)
            q[info.q_slice] = pin.SE3ToXYZQUAT(se3_from_bullet(position, orientation)
                                               * self.bodies[name].T_link_com.inverse())
        return q

    def attach(self, gripper: str, link: str, obj: str) -> None:
        """A fixed constraint holding ``obj`` where it is in the link ``link`` of the robot (PyBullet's
        constraint frames are in the bodies' inertial frames)."""
        T_parent = self._com_pose(link)
        position, orientation = pybullet.getBasePositionAndOrientation(self.bodies[obj].body,
                                                                       physicsClientId=self.client)
        T_parent_child = T_parent.actInv(se3_from_bullet(position, orientation))
        constraint = pybullet.createConstraint(
            self.body.body, self.body.links[link], self.bodies[obj].body, -1, pybullet.JOINT_FIXED, [0, 0, 0],
            T_parent_child.translation.tolist(), [0, 0, 0],
            pin.Quaternion(T_parent_child.rotation).coeffs().tolist(), [0, 0, 0, 1], physicsClientId=self.client)
        pybullet.changeConstraint(constraint, maxForce=1000.0, physicsClientId=self.client)
        self._collide(obj, False)  # welded: the fingers closing on it must not push it out of the weld
        self.constraints[gripper] = (obj, constraint)

    def _collide(self, obj: str, enable: bool) -> None:
        """Contacts between ``obj`` and every link of the robot on or off."""
        for link in self.body.links.values():
            pybullet.setCollisionFilterPair(self.body.body, self.bodies[obj].body, link, -1, int(enable),
                                            physicsClientId=self.client)

    def detach(self, gripper: str) -> None:
        if gripper in self.constraints:
            obj, constraint = self.constraints.pop(gripper)
            pybullet.removeConstraint(constraint, physicsClientId=self.client)
            if all(held != obj for held, _ in self.constraints.values()):
                self._collide(obj, True)

    def _com_pose(self, link: str) -> pin.SE3:
        """World pose of the inertial frame of ``link``."""
        index = self.body.links[link]
        if index < 0:
            position, orientation = pybullet.getBasePositionAndOrientation(self.body.body,
                                                                           physicsClientId=self.client)
        else:
            state = pybullet.getLinkState(self.body.body, index, computeForwardKinematics=1,
                                          physicsClientId=self.client)
            position, orientation = state[0], state[1]
        return se3_from_bullet(position, orientation)

    def close(self) -> None:
        pybullet.disconnect(self.client)


def fall_of(planned: pin.SE3, base: pin.SE3, t: float) -> Fall | None:
    """The fall a base pose shows against the planned base pose at that time (height or tilt beyond
    bounds), or None; the tilt is the angle between the two poses' vertical axes."""
    drop = float(planned.translation[2] - base.translation[2])
    if drop > FALL_DROP:
        return Fall(t, f"fall: the base is {drop:.3f} m below its planned height (bound {FALL_DROP} m)")
    tilt = float(np.arccos(np.clip(planned.rotation[:, 2] @ base.rotation[:, 2], -1.0, 1.0)))
    if tilt > FALL_TILT:
        return Fall(t, f"fall: the base is tilted {tilt:.3f} rad from its planned orientation (bound {FALL_TILT} rad)")
    return None


@dataclass(frozen=True)
class _NoGraph:
    """The estimator's graph when no state is tracked: the legged runner has no supervisor walking the
    graph, so the estimator is given no candidate state and projects nothing."""

    initial_state: str = ""
    states: dict = field(default_factory=dict)


class LeggedRunner:
    """Runs a bundle's segments on a :class:`LeggedSimulation` (module docstring).

    ``vision``: ``"oracle"`` (the default) sees the spec's tags with the runtime's
    :class:`~taskc.run.vision.OracleVision` from the robot's camera, and an
    :class:`~taskc.run.estimation.Estimator` turns the detections into the objects' poses the
    controller uses (held objects follow their gripper when unseen); ``"none"``: no vision at all,
    the objects where the model says (``taskc run --no-vs``'s baseline). The robot's own state
    (encoders, base pose) is the simulation's either way.

    ``object_offsets``: object -> ``(R, t)``, an object-pose error for the vision to find: the object
    truly starts at ``(R · R_planned, p_planned + t)`` (world frame, turned about its own origin), where
    ``(R_planned, p_planned)`` is its pose at the plan's first configuration and the estimator's belief.
    """

    def __init__(self, bundle: Bundle, world: World, vision: str = "oracle",
                 object_offsets: dict[str, pin.SE3] | None = None):
        if vision not in ("oracle", "none"):
            raise SimulationError(f"the legged runtime's vision is `oracle` or `none`, not `{vision}`")
        self.bundle = bundle
        self.world = world
        self.manifest = bundle.manifest
        legged = [r.name for r in self.manifest.robots if not r.fixed_base]
        if len(legged) != 1 or len(self.manifest.robots) != 1:
            raise SimulationError("the legged simulation runs bundles of one legged robot")
        self.name = legged[0]
        self.sim = LeggedSimulation(world, self.name)
        self.robot = build_placo_robot(self.manifest, self.name)
        self.pose = world_pose_function(world)
        self.links = {g.name: g.link for g in self.manifest.robot(self.name).grippers}
        self.soles = [name.split("/", 1)[1] for name in world.feet if name.startswith(f"{self.name}/")]
        self.sole_start: dict[str, np.ndarray] = {}
        self.t = 0.0
        self.vision_mode = vision
        self.vision = OracleVision(self.sim) if vision == "oracle" else None
        base = world.bases[self.name].q_slice
        #: what the estimator takes as its "encoders": the base pose (the IMU + leg odometry stand-in) and joints
        self.state_index = np.concatenate([np.arange(base.start, base.stop), np.asarray(self.sim.q_index)])
        self.estimator = Estimator(world, _NoGraph(), self.state_index, use_vision=vision == "oracle")
        unknown = sorted(set(object_offsets or {}) - set(world.objects))
        if unknown:
            raise SimulationError(f"object offset for {', '.join(unknown)}: not an object of {world.spec_path}")
        self.object_offsets = dict(object_offsets or {})

    def sole_drift(self) -> dict[str, float]:
        """Each sole's horizontal distance (m) from where it stood when the run started."""
        return {sole: float(np.linalg.norm(self.sim.robot_link_pose(sole).translation[:2] - self.sole_start[sole]))
                for sole in self.soles}

    def _sync(self, q: np.ndarray) -> dict[str, float]:
        """PlaCo's base at the measured base pose (at segment start); returns the encoders (fingers excepted:
        PlaCo masks them and they follow the gripper actions, pushed open or not by what they hold)."""
        self.robot.wrapper.set_T_world_fbase(pin.XYZQUATToSE3(q[self.world.bases[self.name].q_slice]).homogeneous)
        fingers = set(self.robot.finger_joints)
        return {j: v for j, v in zip(self.sim.joints, q[self.sim.q_index], strict=True) if j not in fingers}

    def _measure(self) -> tuple[np.ndarray, np.ndarray]:
        """``(q_control, q_true)``: the simulated configuration, and the same with the objects where the
        estimator puts them (from the camera's detections since the last tick)."""
        q_true = self.sim.measure()
        observations = self.vision.update() if self.vision is not None else []
        estimate = self.estimator.update(self.sim.time, q_true[self.state_index], observations, ())
        q = q_true.copy()
        for info in self.world.objects.values():
            q[info.q_slice] = estimate.q_measured[info.q_slice]
        return q, q_true

    def _gripper_actions(self, actions, segment, at_end: bool) -> None:
        for action in actions:
            if action.command == "open":
                held = self.sim.constraints.get(action.gripper)
                self.sim.detach(action.gripper)
                if held is not None:  # the object goes on with the other hand holding it, if any (a hand change)
                    others = [g for g, (obj, _) in self.sim.constraints.items() if obj == held[0]]
                    if others:
                        self.estimator.grasped(held[0], others[0])
                    else:
                        self.estimator.released(held[0])
            self.sim.set_targets(action.joints)
            self.robot.set_joints(action.joints)
            if at_end and action.command == "close" and segment.roles.object is not None:
                self.sim.attach(action.gripper, self.links[action.gripper], segment.roles.object)
                self.estimator.grasped(segment.roles.object, action.gripper)

    def run(self) -> LeggedRunReport:
        started = time.perf_counter()
        first = self.bundle.segment_data(0).q[0]
        truth = first.copy()
        for name, offset in self.object_offsets.items():
            planned = self.world.object_pose(first, name)
            self.world.set_object_pose(truth, name, pin.SE3(offset.rotation @ planned.rotation,
                                                            planned.translation + offset.translation))
        self.sim.reset(truth)
        self.estimator.reset(first, "")
        self.robot.set_joints(dict(zip(self.sim.joints, first[self.sim.q_index], strict=True)))
        self.sole_start = {sole: self.sim.robot_link_pose(sole).translation[:2].copy() for sole in self.soles}
        report = LeggedRunReport(success=False, fall=None, object_errors={}, vision=self.vision_mode)
        for index, segment in enumerate(self.bundle.segments):
            fall = self._segment(index, segment, report)
            if fall is not None:
                report.fall = fall
                break
        q = self.sim.measure()
        for name, placement in self.world.spec.task.goal.objects.items():
            error = se3_from_pose(placement.pose).actInv(self.world.object_pose(q, name))
            report.object_errors[name] = (float(np.linalg.norm(error.translation)),
                                          float(np.linalg.norm(pin.log3(error.rotation))))
        planned = self.bundle.segment_data(len(self.bundle.segments) - 1).q[-1]
        base = self.world.bases[self.name].q_slice
        report.base_drift_m = float(np.linalg.norm(q[base][:2] - planned[base][:2]))
        report.success = report.fall is None and all(
            p <= GOAL_POSITION_TOLERANCE and a <= GOAL_ANGLE_TOLERANCE for p, a in report.object_errors.values())
        report.sim_time_s, report.wall_time_s = self.t, time.perf_counter() - started
        self.sim.close()
        return report

    def _relative_errors(self, stack: SegmentStack, k: int, q: np.ndarray, q_true: np.ndarray) -> tuple:
        """The worst relative-pose task error against its reference at ``t[k]``, as the controller measures
        it (``q``: the estimated objects) and as it truly is (``q_true``): (position m, angle rad) twice."""
        worst = None
        for rel in stack.relative:
            target = pin.XYZQUATToSE3(rel.reference[min(k, len(rel.reference) - 1)])
            values = []
            for config in (q, q_true):
                T_a = self.pose(rel.entry.frame_a.name, config)
                T_b = self.pose(rel.entry.frame_b.name, config)
                values += pose_error(T_a.actInv(T_b), target)
            if worst is None or values[0] > worst[0]:
                worst = tuple(values)
        return worst

    def _segment(self, index: int, segment, report: LeggedRunReport) -> Fall | None:
        data = self.bundle.segment_data(index)
        base = self.world.bases[self.name].q_slice
        self._gripper_actions(segment.gripper_actions.at_start, segment, at_end=False)
        q, _ = self._measure()
        self.robot.set_joints(self._sync(q))
        held = {obj: gripper for obj, (gripper, _) in self.estimator.held.items()}
        stack = SegmentStack(self.robot, segment, data, self.manifest, held)
        stack.start(q, self.pose)
        servoed = any(rel.entry.measurement == "vision" for rel in stack.relative) and self.vision is not None
        series = {"t": [], "position_m": [], "orientation_rad": [], "true_position_m": [], "true_orientation_rad": []}
        previous = self.robot.joint_values()
        for k in range(len(data.t) - 1):
            dt = float(data.t[k + 1] - data.t[k])
            try:
                stack.refresh_held(q, self.pose)
                stack.step(k, q, self.pose)
            except RuntimeError as error:  # PlaCo's QPError: the hard tasks cannot all hold
                return Fall(self.t, f"controller: {error} (segment {index}, tick {k})")
            targets = self.robot.joint_values()
            self.sim.command(targets, (targets - previous) / max(dt, 1e-9))
            previous = targets
            self.sim.step(max(1, round(dt * PHYSICS_HZ)))
            self.t += dt
            q, q_true = self._measure()  # for the next tick
            if stack.relative:
                errors = self._relative_errors(stack, k + 1, q, q_true)
                for key, value in zip(series, (float(data.t[k + 1] - data.t[0]), *errors), strict=True):
                    series[key].append(value)
            fall = fall_of(pin.XYZQUATToSE3(data.q[k + 1][base]), self.sim.base_pose(), self.t)
            if fall is not None:
                return fall
        self._gripper_actions(segment.gripper_actions.at_end, segment, at_end=True)
        self._record(report, index, segment, stack, servoed, series)
        return None

    def _record(self, report: LeggedRunReport, index: int, segment, stack: SegmentStack, servoed: bool,
                series: dict) -> None:
        """The segment's line of the report; the series of the first relative-pose and visual-servoing ones."""
        entry = {"index": index, "transition": segment.transition, "kind": segment.kind,
                 "measurement": "vision" if servoed else ("kinematics" if stack.relative else "none"),
                 "sole_drift_m": self.sole_drift(), "base_height_m": float(self.sim.base_pose().translation[2]),
                 "soft_com_ticks": stack.soft_ticks}
        if series["t"]:
            entry.update(worst_true_position_m=max(series["true_position_m"]),
                         final_true_position_m=series["true_position_m"][-1],
                         final_true_orientation_rad=series["true_orientation_rad"][-1])
            gain = max((rel.entry.gain or 0.0) for rel in stack.relative)
            recorded = {"segment": index, "transition": segment.transition, "measurement": entry["measurement"],
                        "gain_per_s": gain, **series}
            if not report.first_relative:
                report.first_relative = recorded
            if servoed and not report.first_vs:
                camera = self.vision.cameras[0]
                report.first_vs = {**recorded, "camera": camera.frame, "vision_rate_hz": camera.spec.rate_hz}
        report.segments.append(entry)


def run_legged_bundle(bundle_dir: str | Path, world: World | None = None, vision: str = "oracle",
                      object_offsets: dict[str, pin.SE3] | None = None) -> LeggedRunReport:
    """Load a bundle of one legged robot and run it (its spec's world built when not given; object offsets:
    :class:`LeggedRunner`)."""
    bundle = load_bundle(bundle_dir)
    world = world or build_world(bundle.manifest.spec.path)
    if world.planar_bases:  # not a legged robot: its base is not a free-flyer on feet (issue 11)
        raise SimulationError(f"bundle {bundle_dir}: robot(s) {', '.join(world.planar_bases)} have a planar (mobile) "
                              "base, which no runtime moves yet (PyBullet loads robots fixed at their base_pose, the "
                              "legged runtime stands robots on their feet); the plan and the bundle are valid "
                              "(`taskc check` verifies the plan)")
    return LeggedRunner(bundle, world, vision, object_offsets).run()


def is_legged_bundle(bundle_dir: str | Path) -> bool:
    """Whether the bundle's robots stand on their feet (a floating base): the legged runtime runs it."""
    return any(not robot.fixed_base for robot in load_bundle(bundle_dir).manifest.robots)


def run_legged_command(bundle_dir: str | Path, out_dir: str | Path, no_vs: bool, console, **options) -> int:
    """``taskc run BUNDLE --sim`` on a legged bundle: run it (oracle vision, or none with ``--no-vs``), write
    ``report.json`` and the plots to ``out_dir``, print one line per segment; the exit code (0: success).

    ``options``: the other ``taskc run`` flags by name, refused when set (faults, GUI, meshcat, recovery
    and JSON output are the fixed-base runtime's)."""
    unsupported = [f"--{name}" for name, value in options.items() if value]
    if unsupported:
        raise SimulationError(f"bundle {bundle_dir}: the legged runtime does not support {', '.join(unsupported)} "
                              "yet (docs/humanoid.md); run without")
    report = run_legged_bundle(bundle_dir, vision="none" if no_vs else "oracle")
    out = write_legged_report(report, out_dir)
    for segment in report.segments:
        final = segment.get("final_true_position_m")
        error = "" if final is None else (f", task error {final * 1e3:.2f} mm / "
                                          f"{np.degrees(segment['final_true_orientation_rad']):.2f}°")
        console.print(f"  ok   {segment['kind']:8s} {'VS ' if segment['measurement'] == 'vision' else '   '}"
                      f"{segment['transition']}{error}", highlight=False)
    for name, (position, angle) in report.object_errors.items():
        console.print(f"  {name}: {position * 1e3:.2f} mm, {np.degrees(angle):.2f}° from its goal", highlight=False)
    if report.fall is not None:
        console.print(f"[bold red]failed[/] at t = {report.fall.t:.2f} s: {report.fall.cause}", highlight=False)
    elif not report.success:
        console.print(f"[bold red]failed[/]: an object ends beyond {GOAL_POSITION_TOLERANCE * 1e3:g} mm / "
                      f"{np.degrees(GOAL_ANGLE_TOLERANCE):g}° of its goal", highlight=False)
    else:
        console.print("[bold green]success[/]")
    console.print(f"wrote {out / 'report.json'} (legged runtime, vision {report.vision}); "
                  f"{report.sim_time_s:.1f} s simulated in {report.wall_time_s:.1f} s", highlight=False)
    return 0 if report.success else 1


def write_legged_report(report: LeggedRunReport, out_dir: str | Path) -> Path:
    """``report.json``, and in the paper's Fig. 9 layout (the error of a relative-pose task against its
    reference over the segment: position and orientation; measured solid, true dashed)
    ``first_vs.png`` for the first visual-servoing segment and ``first_relative.png`` for the
    first relative-pose segment, in ``out_dir``."""
    import json

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.json").write_text(json.dumps(report.to_json(), indent=1) + "\n")
    for name, series in (("first_vs", report.first_vs), ("first_relative", report.first_relative)):
        if series:
            _plot_errors(series, out / f"{name}.png")
    return out


def _plot_errors(series: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(6, 4.5))
    for axis, key, scale, unit in ((top, "position_m", 1e3, "mm"), (bottom, "orientation_rad", np.degrees(1.0), "deg")):
        axis.plot(series["t"], np.asarray(series[key]) * scale, label="measured (controller)")
        axis.plot(series["t"], np.asarray(series[f"true_{key}"]) * scale, "--", label="true (simulation)")
        axis.set_ylabel(f"{'linear' if unit == 'mm' else 'angular'} error ({unit})")
    top.legend(fontsize=8)
    bottom.set_xlabel("time in segment (s)")
    title = f"segment {series['segment']} ({series['measurement']}, gain {series['gain_per_s']:g}/s"
    if "vision_rate_hz" in series:
        title += f", {series['camera']} at {series['vision_rate_hz']:g} Hz"
    top.set_title(f"{title})\n{series['transition']}", fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
