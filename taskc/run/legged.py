"""A legged robot of a bundle standing in PyBullet, its bundle run by its PlaCo stacks (issue 12).

Physics: the robot's base is free; it stands on a ground plane ``z = 0`` by friction
(:data:`LATERAL_FRICTION` and :data:`SPINNING_FRICTION` on every link: without spinning
friction TALOS turns on its soles); every joint is position-controlled (force
:data:`JOINT_FORCE`) at :data:`PHYSICS_HZ`. Objects and obstacles are the spec's.

Measurement, every control tick: the joint encoders, the base pose (PyBullet's own: a
perfect floating-base estimator, standing in for an IMU with leg odometry) and the object
poses (oracle: no camera here). Control: the segment's :class:`~taskc.run.placo_stack.SegmentStack`
with those measurements (its balance tasks hold the feet and the CoM); the joints it
returns, with their finite-difference velocities, are the motor targets.

Grasps are fixed constraints (``taskc run --grasp fixed``'s model): made when a segment
ends with a ``close`` gripper action on a grasp, removed when a segment starts with
``open``; while an object is welded its contacts with the robot are off (fingers closing on
it would push it out of the weld); the fingers are driven to their spec values with
:data:`FINGER_FORCE`.

Fall: the base more than :data:`FALL_DROP` below its initial height, or tilted more than
:data:`FALL_TILT` from upright, ends the run as a failure naming the cause and the time.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
import pybullet

from taskc.control.bundle import Bundle, load_bundle
from taskc.run.placo_stack import SegmentStack, build_placo_robot
from taskc.run.replay import world_pose_function
from taskc.run.sim_bodies import (
    LoadedBody,
    SimulationError,
    inertial_offset,
    link_indices,
    load_object,
    load_obstacle,
    load_urdf,
    place_root,
    root_pose,
    se3_from_bullet,
)
from taskc.spec.resolve import resolve_path
from taskc.world import World, build_world
from taskc.world.build import se3_from_pose

PHYSICS_HZ = 1000.0
JOINT_FORCE = 300.0  # N·m
FINGER_FORCE = 5.0  # N·m
POSITION_GAIN, VELOCITY_GAIN = 0.5, 1.0  # PyBullet's position-control gains (stiff: a sagging hip tips TALOS)
LATERAL_FRICTION = 1.0
SPINNING_FRICTION = 0.01
FALL_DROP = 0.25  # m below the initial base height
FALL_TILT = 0.5  # rad from upright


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
    #: the first relative-pose segment: (t, position error m, orientation error rad) per tick
    first_relative: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {"success": self.success, "fall": None if self.fall is None else vars(self.fall),
                "object_errors": {k: {"position_m": p, "angle_rad": a} for k, (p, a) in self.object_errors.items()},
                "segments": self.segments, "base_drift_m": self.base_drift_m, "sim_time_s": self.sim_time_s,
                "wall_time_s": self.wall_time_s}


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
        for obstacle in spec.environment.obstacles:
            load_obstacle(self.client, obstacle, base_dir)
        for link in [-1, *range(pybullet.getNumJoints(body, physicsClientId=self.client))]:
            pybullet.changeDynamics(body, link, lateralFriction=LATERAL_FRICTION,
                                    spinningFriction=SPINNING_FRICTION, physicsClientId=self.client)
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

    def base_pose(self) -> pin.SE3:
        return root_pose(self.client, self.body)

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


def fall_of(initial: pin.SE3, base: pin.SE3, t: float) -> Fall | None:
    """The fall a base pose shows (height or tilt beyond bounds), or None."""
    drop = float(initial.translation[2] - base.translation[2])
    if drop > FALL_DROP:
        return Fall(t, f"fall: the base is {drop:.3f} m below its initial height (bound {FALL_DROP} m)")
    tilt = float(np.arccos(np.clip(base.rotation[2, 2], -1.0, 1.0)))
    if tilt > FALL_TILT:
        return Fall(t, f"fall: the base is tilted {tilt:.3f} rad from upright (bound {FALL_TILT} rad)")
    return None


class LeggedRunner:
    """Runs a bundle's segments on a :class:`LeggedSimulation` (module docstring)."""

    def __init__(self, bundle: Bundle, world: World):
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
        self.t = 0.0

    def _sync(self, q: np.ndarray) -> dict[str, float]:
        """PlaCo's base at the measured base pose; returns the encoders (fingers excepted: PlaCo masks them
        and they follow the gripper actions, pushed open or not by what they hold)."""
        self.robot.wrapper.set_T_world_fbase(pin.XYZQUATToSE3(q[self.world.bases[self.name].q_slice]).homogeneous)
        fingers = set(self.robot.finger_joints)
        return {j: v for j, v in zip(self.sim.joints, q[self.sim.q_index], strict=True) if j not in fingers}

    def _gripper_actions(self, actions, segment, at_end: bool) -> None:
        for action in actions:
            if action.command == "open":
                self.sim.detach(action.gripper)
            self.sim.set_targets(action.joints)
            self.robot.set_joints(action.joints)
            if at_end and action.command == "close" and segment.roles.object is not None:
                self.sim.attach(action.gripper, self.links[action.gripper], segment.roles.object)

    def run(self) -> LeggedRunReport:
        started = time.perf_counter()
        first = self.bundle.segment_data(0).q[0]
        self.sim.reset(first)
        self.robot.set_joints(dict(zip(self.sim.joints, first[self.sim.q_index], strict=True)))
        initial = self.sim.base_pose()
        report = LeggedRunReport(success=False, fall=None, object_errors={})
        for index, segment in enumerate(self.bundle.segments):
            fall = self._segment(index, segment, initial, report)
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
        report.success = report.fall is None
        report.sim_time_s, report.wall_time_s = self.t, time.perf_counter() - started
        self.sim.close()
        return report

    def _segment(self, index: int, segment, initial: pin.SE3, report: LeggedRunReport) -> Fall | None:
        data = self.bundle.segment_data(index)
        self._gripper_actions(segment.gripper_actions.at_start, segment, at_end=False)
        q = self.sim.measure()
        self._sync(q)
        stack = SegmentStack(self.robot, segment, data, self.manifest)
        stack.start(q, self.pose)
        record = not report.first_relative and bool(stack.relative)
        series = {"t": [], "position_m": [], "orientation_rad": []}
        previous = self.robot.joint_values()
        worst = 0.0
        for k in range(len(data.t) - 1):
            dt = float(data.t[k + 1] - data.t[k])
            q = self.sim.measure()
            try:
                stack.step(k, q, self.pose, self._sync(q))
            except RuntimeError as error:  # PlaCo's QPError: the hard tasks cannot all hold
                return Fall(self.t, f"controller: {error} (segment {index}, tick {k})")
            targets = self.robot.joint_values()
            self.sim.command(targets, (targets - previous) / max(dt, 1e-9))
            previous = targets
            self.sim.step(max(1, round(dt * PHYSICS_HZ)))
            self.t += dt
            errors = stack.errors()
            if errors:
                position, orientation = max(errors.values())
                worst = max(worst, position)
                if record:
                    series["t"].append(float(data.t[k + 1]))
                    series["position_m"].append(position)
                    series["orientation_rad"].append(orientation)
            fall = fall_of(initial, self.sim.base_pose(), self.t)
            if fall is not None:
                return fall
        self._gripper_actions(segment.gripper_actions.at_end, segment, at_end=True)
        if record:
            report.first_relative = {"segment": index, "transition": segment.transition, **series}
        report.segments.append({"index": index, "transition": segment.transition, "kind": segment.kind,
                                "worst_task_position_error_m": worst,
                                "base_height_m": float(self.sim.base_pose().translation[2])})
        return None


def run_legged_bundle(bundle_dir: str | Path, world: World | None = None) -> LeggedRunReport:
    """Load a bundle of one legged robot and run it (its spec's world built when not given)."""
    bundle = load_bundle(bundle_dir)
    world = world or build_world(bundle.manifest.spec.path)
    return LeggedRunner(bundle, world).run()


def write_legged_report(report: LeggedRunReport, out_dir: str | Path) -> Path:
    """``report.json`` and ``first_relative.png`` (the paper's Fig. 9 layout: the error of the first
    relative-pose segment's task, position and orientation, against time) in ``out_dir``."""
    import json

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.json").write_text(json.dumps(report.to_json(), indent=1) + "\n")
    series = report.first_relative
    if series:
        figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(6, 4.5))
        top.plot(series["t"], np.asarray(series["position_m"]) * 1e3)
        top.set_ylabel("position error (mm)")
        bottom.plot(series["t"], np.degrees(series["orientation_rad"]))
        bottom.set_ylabel("orientation error (deg)")
        bottom.set_xlabel("time in segment (s)")
        top.set_title(f"segment {series['segment']}: {series['transition']}", fontsize=9)
        figure.tight_layout()
        figure.savefig(out / "first_relative.png", dpi=120)
        plt.close(figure)
    return out
