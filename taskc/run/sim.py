"""The physics simulation of a spec's scene (PyBullet) and the messages the runtime sends it.

The loop talks to it through three messages, so that a ROS 2 bridge or a real robot can
stand in its place: :class:`JointCommand` in (position + velocity targets), a
:class:`JointMeasurement` out (encoders), and gripper actions (:meth:`Simulation.command_gripper`).
Everything else (:meth:`Simulation.object_poses`, :meth:`Simulation.frame_pose`) is ground
truth, for the oracle vision, for fault injection and for reports, never for control.

Conventions:

* Frames are the world model's (:mod:`taskc.world.build`): the same names, and the same
  poses for the same configuration (:mod:`taskc.run.sim_bodies` says how PyBullet's
  inertial base frames are converted). Poses are ``pin.SE3``, ``T_world_frame``.
* Joint layout: :attr:`Simulation.joint_names` are the robots' joints in the world's ``q``
  order (``"<robot>/<joint>"``; 1-DoF revolute or prismatic joints only), at
  :attr:`Simulation.q_index` in the world's ``q``. A measurement follows that layout; a
  command follows :attr:`Simulation.commanded_joints`, the same without the grippers'
  joints, which :meth:`Simulation.command_gripper` drives (closed on an object, a finger
  stops and pushes with its URDF effort limit).
* Time: ``t = steps / physics_hz`` since the simulation was built, in seconds.

Joint motors: PyBullet's position control solves, each physics step of length ``dt``, for
the joint velocity ``v⁺ = v + kp (q* - q) / dt + kd (v* - v)`` within the URDF effort limit;
``kp`` and ``kd`` are :attr:`SimSettings.position_gain` and :attr:`SimSettings.velocity_gain`.

Grasps hold by friction between the real fingers and the object (``grasp_mode="friction"``,
the default), or, with ``grasp_mode="fixed"``, by a fixed constraint that
:meth:`Simulation.attach` creates at the current relative pose of the gripper's link and
the object. Fingers of one gripper are coupled by gear constraints so that they move as
the spec's open/closed values say (PyBullet ignores URDF ``<mimic>``).

A blow-up (a NaN, or a joint or object velocity beyond the settings' bounds) raises
:class:`SimulationBlowUp` from :meth:`Simulation.step`, naming the body and the value.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pinocchio as pin
import pybullet

from taskc.run.sim_bodies import (
    DEFAULT_COLLISION_FILTER,
    FrameAnchor,
    LoadedBody,
    SimulationError,
    bullet_from_se3,
    collision_filters,
    frame_anchors,
    inertial_offset,
    link_indices,
    load_object,
    load_obstacle,
    load_urdf,
    place_root,
    root_pose,
    se3_from_bullet,
    set_friction,
)
from taskc.spec.models import Friction
from taskc.spec.resolve import resolve_path
from taskc.world import World
from taskc.world.build import se3_from_pose

__all__ = [
    "GraspMode",
    "JointCommand",
    "JointMeasurement",
    "SimSettings",
    "Simulation",
    "SimulationBlowUp",
    "SimulationError",
]

GraspMode = Literal["friction", "fixed"]


def _frozen_array(values) -> np.ndarray:
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class JointCommand:
    """Joint targets, in :attr:`Simulation.commanded_joints` order.

    ``positions`` (rad or m) and ``velocities`` (rad/s or m/s): the motor tracks both
    (see the module docstring). Arrays are copied and made read-only.
    """

    positions: np.ndarray
    velocities: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "positions", _frozen_array(self.positions))
        object.__setattr__(self, "velocities", _frozen_array(self.velocities))


@dataclass(frozen=True)
class JointMeasurement:
    """Encoders at ``t`` (s): positions (rad, m), velocities of :attr:`Simulation.joint_names`."""

    t: float
    positions: np.ndarray
    velocities: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "positions", _frozen_array(self.positions))
        object.__setattr__(self, "velocities", _frozen_array(self.velocities))


@dataclass(frozen=True)
class SimSettings:
    """How the scene is simulated.

    ``physics_hz``: physics steps per second (a :meth:`Simulation.step` of ``dt`` runs
    ``dt * physics_hz`` of them; the control rate is the caller's). ``position_gain`` and
    ``velocity_gain``: the motors' ``kp`` and ``kd`` (module docstring). Blow-up bounds:
    ``max_joint_speed`` (rad/s or m/s), ``max_object_speed`` (m/s), ``max_object_spin`` (rad/s).
    ``joint_offsets``: calibration errors, ``"<robot>/<joint>" -> offset``: when the runtime
    commands or measures ``q``, the simulated joint is at ``q + offset``. ``finger_speed``:
    the fingers' speed cap (m/s or rad/s, below the URDF's own limit where lower), a real
    hand's (the Franka Hand's fingers move at 0.05 m/s): opening at the URDF's 0.2 m/s
    released a squeezed box with a kick of 5 mm and more (box flip, seed 6).
    """

    physics_hz: float = 1000.0
    grasp_mode: GraspMode = "friction"
    gui: bool = False
    gravity: float = -9.81
    position_gain: float = 0.2
    velocity_gain: float = 1.0
    solver_iterations: int = 50
    max_joint_speed: float = 100.0
    max_object_speed: float = 100.0
    max_object_spin: float = 1000.0
    joint_offsets: dict[str, float] = field(default_factory=dict)
    finger_speed: float = 0.05

    def __post_init__(self):
        if not self.physics_hz > 0:
            raise SimulationError(f"physics_hz must be > 0, got {self.physics_hz}")
        if not self.finger_speed > 0:
            raise SimulationError(f"finger_speed must be > 0, got {self.finger_speed}")
        if self.grasp_mode not in ("friction", "fixed"):
            raise SimulationError(
                f"grasp_mode must be `friction` or `fixed`, got `{self.grasp_mode}`"
            )


class SimulationBlowUp(SimulationError):
    """The physics diverged: ``what`` (a joint or object) had ``value`` at time ``t``."""

    def __init__(self, t: float, what: str, value: str):
        super().__init__(
            f"simulation blow-up at t={t:.4f} s: {what} {value}; the run cannot go on "
            "(a command far from the measured state, or interpenetrating bodies)"
        )
        self.t, self.what, self.value = t, what, value


@dataclass(frozen=True)
class _Joint:
    """A simulated robot joint: body, PyBullet index, URDF effort and speed limits, offset."""

    name: str
    body: int
    index: int
    effort: float
    max_velocity: float
    offset: float


@dataclass(frozen=True)
class _Gripper:
    """A spec gripper in PyBullet: its link, its fingers (rows of ``joint_names``), their values,
    and the broadphase filter ``(group, mask)`` of each finger's link
    (:meth:`Simulation._renew_contacts`)."""

    name: str
    body: int
    link: int
    joints: tuple[int, ...]
    open: tuple[float, ...]
    closed: tuple[float, ...]
    filters: tuple[tuple[int, int], ...]


@dataclass(frozen=True)
class _MotorGroup:
    """The joints of one PyBullet body: rows of :attr:`Simulation.joint_names`, indices, limits."""

    body: int
    rows: np.ndarray
    indices: list[int]
    offsets: np.ndarray
    forces: list[float]


def _motor_groups(joints: list[_Joint], rows: list[int]) -> list[_MotorGroup]:
    """``rows`` of ``joints`` grouped by body: one motor call and one state call per robot."""
    rows_by_body: dict[int, list[int]] = {}
    for row in rows:
        rows_by_body.setdefault(joints[row].body, []).append(row)
    return [
        _MotorGroup(
            body,
            np.array(rows, dtype=int),
            [joints[r].index for r in rows],
            np.array([joints[r].offset for r in rows]),
            [
                joints[r].effort if math.isfinite(joints[r].effort) else UNLIMITED_EFFORT
                for r in rows
            ],
        )
        for body, rows in rows_by_body.items()
    ]


#: Motor force (N or N m) and finger speed (m/s or rad/s) for a joint whose URDF gives no limit.
UNLIMITED_EFFORT = 1e4
UNLIMITED_VELOCITY = 10.0


class Simulation:
    """The scene of ``world``'s spec in PyBullet (see the module docstring for frames and layouts).

    Built at the world's initial configuration; :meth:`reset` puts it anywhere else.
    Use it as a context manager, or call :meth:`close`, to release the PyBullet client.
    """

    def __init__(self, world: World, settings: SimSettings | None = None):
        self.world = world
        self.settings = settings or SimSettings()
        self.physics_dt = 1.0 / self.settings.physics_hz
        if self.settings.gui and not os.environ.get("DISPLAY"):
            # PyBullet's GUI without an X display ends the whole process instead of failing.
            raise SimulationError("the simulation GUI needs a display (DISPLAY is not set); "
                                  "run without --gui, or under X (e.g. `xvfb-run`)")
        self.client = pybullet.connect(pybullet.GUI if self.settings.gui else pybullet.DIRECT)
        self._steps = 0
        try:
            self._configure_physics()
            self._bodies: dict[str, LoadedBody] = {}
            self._load_scene()
            self._joints = self._map_joints()
            self._grippers = self._map_grippers()
            self._couple_fingers()
            self.anchors: dict[str, FrameAnchor] = frame_anchors(world, self._bodies)
        except BaseException:
            pybullet.disconnect(self.client)
            raise
        self._offsets = np.array([j.offset for j in self._joints])
        self.joint_names: tuple[str, ...] = tuple(j.name for j in self._joints)
        self.q_index = np.array([world.q_names.index(n) for n in self.joint_names], dtype=int)
        finger = {k for g in self._grippers.values() for k in g.joints}
        self._commanded = np.array(
            [k for k in range(len(self._joints)) if k not in finger], dtype=int
        )
        self._groups = _motor_groups(self._joints, list(range(len(self._joints))))
        self._command_groups = _motor_groups(self._joints, self._commanded.tolist())
        self.commanded_joints: tuple[str, ...] = tuple(self.joint_names[k] for k in self._commanded)
        self._targets = np.zeros(len(self._joints))
        self._target_velocities = np.zeros(len(self._joints))
        self._attachments: dict[str, tuple[str, int]] = {}  # gripper -> (object, constraint id)
        self._last_states: tuple[int, np.ndarray, np.ndarray] = (-1, np.empty(0), np.empty(0))
        self.reset(world.initial_configuration())

    # ------------------------------------------------------------------ building

    def _configure_physics(self) -> None:
        pybullet.setGravity(0, 0, self.settings.gravity, physicsClientId=self.client)
        pybullet.setPhysicsEngineParameter(
            fixedTimeStep=self.physics_dt,
            numSubSteps=0,
            numSolverIterations=self.settings.solver_iterations,
            deterministicOverlappingPairs=1,
            physicsClientId=self.client,
        )

    def _load_scene(self) -> None:
        spec, base_dir = self.world.spec, self.world.document.base_dir
        for robot in spec.robots:
            path = resolve_path(robot.urdf, base_dir, robot.package_dirs, "URDF")
            body = load_urdf(self.client, path, base_dir, robot.package_dirs, fixed=True)
            loaded = LoadedBody(
                body, inertial_offset(self.client, body), link_indices(self.client, body)
            )
            place_root(self.client, loaded, se3_from_pose(robot.base_pose))
            self._bodies[robot.name] = loaded
        for obj in spec.objects:
            self._bodies[obj.name] = load_object(self.client, obj, base_dir)
        for obstacle in spec.environment.obstacles:
            self._bodies[f"env/{obstacle.name}"] = load_obstacle(self.client, obstacle, base_dir)

    def _map_joints(self) -> list[_Joint]:
        """The world's robot joints, matched by name to PyBullet joints of same type and limits."""
        model, offsets = self.world.model, dict(self.settings.joint_offsets)
        joints = []
        for robot in self.world.spec.robots:
            body = self._bodies[robot.name].body
            by_name = {}
            for index in range(pybullet.getNumJoints(body, physicsClientId=self.client)):
                info = pybullet.getJointInfo(body, index, physicsClientId=self.client)
                by_name[info[1].decode()] = info
            for name in self.world.robot_joint_names[robot.name]:
                scoped = f"{robot.name}/{name}"
                joint_id = model.getJointId(scoped)
                info = by_name.get(name)
                if info is None:
                    raise SimulationError(
                        f"robot `{robot.name}`: joint `{name}` of the world model is not in "
                        "PyBullet's model of its URDF"
                    )
                kind = {
                    pybullet.JOINT_REVOLUTE: "revolute",
                    pybullet.JOINT_PRISMATIC: "prismatic",
                }.get(info[2])
                if model.nqs[joint_id] != 1 or kind is None:
                    raise SimulationError(
                        f"joint `{scoped}`: the simulation supports 1-DoF revolute and "
                        "prismatic joints only (continuous and multi-DoF joints are not yet)"
                    )
                q = model.idx_qs[joint_id]
                lower, upper = model.lowerPositionLimit[q], model.upperPositionLimit[q]
                if abs(lower - info[8]) > 1e-6 or abs(upper - info[9]) > 1e-6:
                    raise SimulationError(
                        f"joint `{scoped}`: limits differ between the world model "
                        f"[{lower}, {upper}] and PyBullet [{info[8]}, {info[9]}]"
                    )
                effort = info[10] if info[10] > 0 else math.inf
                max_velocity = info[11] if info[11] > 0 else UNLIMITED_VELOCITY
                joints.append(
                    _Joint(
                        scoped, body, info[0], effort, max_velocity, float(offsets.pop(scoped, 0.0))
                    )
                )
        if offsets:
            raise SimulationError(
                f"joint offsets name unknown joints: {', '.join(sorted(offsets))} "
                f"(joints are `<robot>/<joint>`, e.g. `{joints[0].name}`)"
            )
        if len(joints) != len(self.world.q_names) - 7 * len(self.world.objects):
            raise SimulationError(
                "the world's robot coordinates and the simulated joints disagree in number"
            )
        return joints

    def _map_grippers(self) -> dict[str, _Gripper]:
        position = {j.name: k for k, j in enumerate(self._joints)}
        grippers = {}
        base_dir = self.world.document.base_dir
        for robot in self.world.spec.robots:
            loaded = self._bodies[robot.name]
            filters = collision_filters(resolve_path(robot.urdf, base_dir, robot.package_dirs, "URDF"))
            for gripper in robot.grippers:
                if gripper.link not in loaded.links:
                    raise SimulationError(
                        f"gripper `{robot.name}/{gripper.name}`: link `{gripper.link}` is "
                        "not in PyBullet's model of the URDF"
                    )
                indices = tuple(position[f"{robot.name}/{j.joint}"] for j in gripper.joints)
                # a joint's child link has the joint's index; getJointInfo[12] is its name
                links = [
                    pybullet.getJointInfo(loaded.body, self._joints[k].index,
                                          physicsClientId=self.client)[12]
                    for k in indices
                ]
                grippers[f"{robot.name}/{gripper.name}"] = _Gripper(
                    f"{robot.name}/{gripper.name}",
                    loaded.body,
                    loaded.links[gripper.link],
                    indices,
                    tuple(j.open for j in gripper.joints),
                    tuple(j.closed for j in gripper.joints),
                    tuple(filters.get(link.decode(), DEFAULT_COLLISION_FILTER) for link in links),
                )
        return grippers

    def _couple_fingers(self) -> None:
        """Gear every finger of a gripper to its first: ``v_0 + r v_k = 0``, ``r = -Δ_0 / Δ_k``.

        ``Δ = closed - open``: the fingers move together from open to closed.
        """
        for gripper in self._grippers.values():
            first = self._joints[gripper.joints[0]]
            span_first = gripper.closed[0] - gripper.open[0]
            for k in range(1, len(gripper.joints)):
                other = self._joints[gripper.joints[k]]
                span = gripper.closed[k] - gripper.open[k]
                if span_first == 0 or span == 0:
                    continue
                constraint = pybullet.createConstraint(
                    first.body,
                    first.index,
                    other.body,
                    other.index,
                    pybullet.JOINT_GEAR,
                    [1, 0, 0],
                    [0, 0, 0],
                    [0, 0, 0],
                    physicsClientId=self.client,
                )
                force = 2 * min(max(first.effort, other.effort), UNLIMITED_EFFORT)
                pybullet.changeConstraint(
                    constraint,
                    gearRatio=-span_first / span,
                    erp=0.1,
                    maxForce=force,
                    physicsClientId=self.client,
                )

    # ------------------------------------------------------------------ state

    @property
    def time(self) -> float:
        """Simulated time since the simulation was built (s)."""
        return self._steps * self.physics_dt

    @property
    def grippers(self) -> tuple[str, ...]:
        return tuple(self._grippers)

    def reset(self, q_world: np.ndarray) -> None:
        """Put robots and objects at rest at the world configuration ``q_world``.

        Motor targets become the new joint positions (the robot holds still), fixed
        attachments are removed; simulated time goes on.
        """
        q_world = np.asarray(q_world, dtype=float)
        if q_world.shape != (self.world.nq,):
            raise SimulationError(
                f"reset: expected a world configuration of {self.world.nq} values, "
                f"got shape {q_world.shape}"
            )
        for gripper in list(self._attachments):
            self.detach(gripper)
        positions = q_world[self.q_index]
        for joint, value in zip(self._joints, positions, strict=False):
            pybullet.resetJointState(
                joint.body, joint.index, value + joint.offset, 0.0, physicsClientId=self.client
            )
        self._targets = positions.copy()
        self._target_velocities = np.zeros(len(self._joints))
        for name, info in self.world.objects.items():
            place_root(self.client, self._bodies[name], pin.XYZQUATToSE3(q_world[info.q_slice]))
        self._last_states = (-1, np.empty(0), np.empty(0))
        self._drive()
        for gripper in self._grippers.values():
            self._drive_fingers(gripper)

    def apply(self, command: JointCommand) -> None:
        """Set the motor targets of :attr:`commanded_joints` (held until the next command)."""
        expected = (len(self._commanded),)
        if command.positions.shape != expected or command.velocities.shape != expected:
            raise SimulationError(
                f"JointCommand: expected {expected[0]} positions and velocities "
                f"({', '.join(self.commanded_joints)}), got {command.positions.shape[0]} and "
                f"{command.velocities.shape[0]}"
            )
        if not (np.all(np.isfinite(command.positions)) and np.all(np.isfinite(command.velocities))):
            raise SimulationError("JointCommand holds a NaN or an infinity; refused")
        self._targets[self._commanded] = command.positions
        self._target_velocities[self._commanded] = command.velocities
        self._drive()

    def command_gripper(self, gripper: str, action: Literal["open", "close"]) -> None:
        """Drive ``gripper``'s finger joints to their spec ``open`` or ``closed`` values.

        The fingers move under their URDF effort limit: closing on an object, they stop
        on it and squeeze it with that force (the friction grasp).
        """
        info = self._gripper(gripper)
        if action not in ("open", "close"):
            raise SimulationError(
                f"gripper `{gripper}`: action must be `open` or `close`, got `{action}`"
            )
        values = info.open if action == "open" else info.closed
        for k, value in zip(info.joints, values, strict=False):
            self._targets[k], self._target_velocities[k] = value, 0.0
        self._anchor_fingers(info, action == "close")
        if action == "open":
            self._renew_contacts(info)
        self._drive_fingers(info)

    def _anchor_fingers(self, gripper: _Gripper, anchored: bool) -> None:
        """Bullet's friction anchors on ``gripper``'s finger links: on while it closes and holds, off once it opens.

        An anchor (``<friction_anchor/>``, which the Panda URDF sets on its fingers) pins a contact
        point to both bodies: it keeps a squeezed grasp from creeping, and, left on while the fingers
        open, makes the object follow a finger (the box flip's releases slid the box 7-10 mm along
        the table at the finger's speed, then the retreat lifted it). A real pad pushes, never pulls.
        Turning the flag off governs new points only: the points already kept are dropped by
        :meth:`_renew_contacts`.
        """
        for k in gripper.joints:
            joint = self._joints[k]
            pybullet.changeDynamics(joint.body, joint.index, frictionAnchor=int(anchored),
                                    physicsClientId=self.client)

    def _renew_contacts(self, gripper: _Gripper) -> None:
        """Drop the contact points Bullet keeps for ``gripper``'s fingers: the next step finds them anew.

        Bullet keeps up to four points per touching pair from step to step (its persistent
        manifold). Each step it moves a kept point with both bodies but leaves the point's
        normal in world axes as it was found, and an anchored point (:meth:`_anchor_fingers`) is
        not even replaced by a new one while its friction stays inside the cone. A grasp carried
        through a turn therefore holds by points whose normals no longer match the pads: after
        the box flip's handover (the box turned over in the hand), a finger held the box through
        points whose normal had a component along the finger's own opening motion, and, once
        open, the finger pulled the box 7.6 mm along with it (campaign trial 10) or tipped it
        3.8° (trial 1); a real pad pushes along its own normal only. Re-creating the finger
        links' broadphase entries (``setCollisionFilterGroupMask`` with the links' own filter:
        Bullet's ``refreshBroadphaseProxy``) discards their pairs and points; the collision
        detection of the next step, which runs before its solver, finds every contact again from
        the geometry, with its true normal. Nothing else changes: same bodies, filters,
        friction.
        """
        for k, (group, mask) in zip(gripper.joints, gripper.filters, strict=True):
            joint = self._joints[k]
            pybullet.setCollisionFilterGroupMask(joint.body, joint.index, group, mask,
                                                 physicsClientId=self.client)

    def _drive_fingers(self, gripper: _Gripper) -> None:
        """Send ``gripper``'s finger targets, the speed capped at the fingers' URDF limit and ``finger_speed``."""
        for k in gripper.joints:
            joint = self._joints[k]
            pybullet.setJointMotorControl2(
                joint.body,
                joint.index,
                pybullet.POSITION_CONTROL,
                targetPosition=self._targets[k] + joint.offset,
                force=min(joint.effort, UNLIMITED_EFFORT),
                maxVelocity=min(joint.max_velocity, self.settings.finger_speed),
                positionGain=self.settings.position_gain,
                velocityGain=self.settings.velocity_gain,
                physicsClientId=self.client,
            )

    def _drive(self) -> None:
        """Send the commanded joints' current targets to their motors (one array call per robot)."""
        kp, kd = self.settings.position_gain, self.settings.velocity_gain
        for group in self._command_groups:
            pybullet.setJointMotorControlArray(
                group.body,
                group.indices,
                pybullet.POSITION_CONTROL,
                targetPositions=(self._targets[group.rows] + group.offsets).tolist(),
                targetVelocities=self._target_velocities[group.rows].tolist(),
                forces=group.forces,
                positionGains=[kp] * len(group.rows),
                velocityGains=[kd] * len(group.rows),
                physicsClientId=self.client,
            )

    def _joint_states(self) -> tuple[np.ndarray, np.ndarray]:
        """Simulated positions (offsets included) and velocities of :attr:`joint_names`."""
        positions, velocities = np.empty(len(self._joints)), np.empty(len(self._joints))
        for group in self._groups:
            states = pybullet.getJointStates(group.body, group.indices, physicsClientId=self.client)
            positions[group.rows] = [state[0] for state in states]
            velocities[group.rows] = [state[1] for state in states]
        return positions, velocities

    def step(self, dt: float | None = None) -> None:
        """Advance by ``dt`` seconds (default one physics step): ``dt * physics_hz`` physics steps.

        ``dt`` must be a whole number of physics steps. Raises :class:`SimulationBlowUp` if the
        physics diverged.
        """
        count = 1 if dt is None else round(dt * self.settings.physics_hz)
        if dt is not None and (count < 1 or abs(count * self.physics_dt - dt) > 1e-9):
            raise SimulationError(
                f"step: dt={dt} s is not a whole number of physics steps of "
                f"{self.physics_dt} s (physics_hz {self.settings.physics_hz:g})"
            )
        for _ in range(count):
            pybullet.stepSimulation(physicsClientId=self.client)
        self._steps += count
        self._check_blow_up()

    def _check_blow_up(self) -> None:
        settings = self.settings
        positions, velocities = self._joint_states()
        self._last_states = (self._steps, positions, velocities)
        bad = ~(np.isfinite(positions) & (np.abs(velocities) <= settings.max_joint_speed))
        if np.any(bad):
            k = int(np.flatnonzero(bad)[0])
            raise SimulationBlowUp(
                self.time,
                f"joint `{self.joint_names[k]}`",
                f"at q={positions[k]}, velocity {velocities[k]}",
            )
        for name in self.world.objects:
            linear, angular = pybullet.getBaseVelocity(
                self._bodies[name].body, physicsClientId=self.client
            )
            speed, spin = np.linalg.norm(linear), np.linalg.norm(angular)
            if not (speed <= settings.max_object_speed and spin <= settings.max_object_spin):
                raise SimulationBlowUp(
                    self.time, f"object `{name}`", f"moving at {speed} m/s, {spin} rad/s"
                )

    def measure(self) -> JointMeasurement:
        """The encoders now: :attr:`joint_names`' positions (offsets removed) and velocities."""
        steps, positions, velocities = self._last_states
        if steps != self._steps:
            positions, velocities = self._joint_states()
        return JointMeasurement(self.time, positions - self._offsets, velocities)

    # ------------------------------------------------------------------ ground truth

    def true_positions(self) -> np.ndarray:
        """The simulated joints where they are (calibration offsets included, unlike :meth:`measure`)."""
        return self.measure().positions + self._offsets

    def object_poses(self) -> dict[str, pin.SE3]:
        """True ``T_world_object`` of every object (its frame: URDF root link or shape centre)."""
        return {name: root_pose(self.client, self._bodies[name]) for name in self.world.objects}

    def set_object_pose(self, name: str, T_world_object: pin.SE3) -> None:
        """Teleport object ``name`` to ``T_world_object`` at rest; a fixed attachment follows."""
        if name not in self.world.objects:
            raise SimulationError(
                f"no object `{name}` (objects: {', '.join(self.world.objects) or 'none'})"
            )
        place_root(self.client, self._bodies[name], T_world_object)
        for gripper, (obj, _) in list(self._attachments.items()):
            if obj == name:
                self.detach(gripper)
                self.attach(gripper, name)

    def frame_pose(self, name: str) -> pin.SE3:
        """True ``T_world_frame`` of a world-model frame (link, gripper, camera, tag, ...)."""
        anchor = self.anchors.get(name)
        if anchor is None:
            raise SimulationError(f"frame `{name}` is not a frame of the simulated scene")
        return self.link_pose(anchor.body, anchor.link) * anchor.T_link_frame

    def link_pose(self, body: int | None, link: int) -> pin.SE3:
        """``T_world_link`` of a PyBullet link (``-1``: the root link; body ``None``: the world)."""
        if body is None:
            return pin.SE3.Identity()
        if link == -1:
            loaded = next(b for b in self._bodies.values() if b.body == body)
            return root_pose(self.client, loaded)
        state = pybullet.getLinkState(
            body, link, computeForwardKinematics=True, physicsClientId=self.client
        )
        return se3_from_bullet(state[4], state[5])

    def body_id(self, name: str) -> int:
        """PyBullet id of a robot, an object or an obstacle (``env/<obstacle>``)."""
        if name not in self._bodies:
            raise SimulationError(f"no body `{name}` (bodies: {', '.join(self._bodies)})")
        return self._bodies[name].body

    def set_friction(self, name: str, friction: Friction) -> None:
        """Change the friction of every link of an object or an obstacle (``env/<obstacle>``)."""
        set_friction(self.client, self.body_id(name), friction)

    def surface_body(self, surface: str) -> str:
        """The obstacle (``env/<obstacle>``) that carries environment surface ``surface``.

        Found by a ray along the surface normal through its centre, from 1 cm above to 1 cm below.
        """
        info = self.world.surfaces.get(surface)
        if info is None or info.owner is not None:
            raise SimulationError(f"`{surface}` is not an environment contact surface")
        pose = self.frame_pose(surface)
        normal = pose.rotation[:, 2]
        start, end = pose.translation + 0.01 * normal, pose.translation - 0.01 * normal
        hit = pybullet.rayTest(start.tolist(), end.tolist(), physicsClientId=self.client)[0][0]
        for name, loaded in self._bodies.items():
            if loaded.body == hit and name.startswith("env/"):
                return name
        raise SimulationError(f"surface `{surface}` lies on no obstacle: nothing under its centre")

    # ------------------------------------------------------------------ fixed grasps

    def attach(self, gripper: str, obj: str) -> None:
        """Fix ``obj`` to ``gripper``'s link at their relative pose now (grasp mode ``fixed``)."""
        if self.settings.grasp_mode != "fixed":
            raise SimulationError(
                "attach: this simulation holds grasps by friction (grasp_mode `friction`); "
                "build it with grasp_mode `fixed` to attach objects"
            )
        info = self._gripper(gripper)
        if obj not in self.world.objects:
            raise SimulationError(f"attach: no object `{obj}`")
        if gripper in self._attachments:
            raise SimulationError(
                f"attach: gripper `{gripper}` already holds `{self._attachments[gripper][0]}`"
            )
        child = self._bodies[obj].body
        state = pybullet.getLinkState(
            info.body, info.link, computeForwardKinematics=True, physicsClientId=self.client
        )
        T_world_parent_com = se3_from_bullet(state[0], state[1])
        T_world_child_com = se3_from_bullet(
            *pybullet.getBasePositionAndOrientation(child, physicsClientId=self.client)
        )
        position, orientation = bullet_from_se3(T_world_parent_com.inverse() * T_world_child_com)
        constraint = pybullet.createConstraint(
            info.body,
            info.link,
            child,
            -1,
            pybullet.JOINT_FIXED,
            [0, 0, 0],
            position,
            [0, 0, 0],
            parentFrameOrientation=orientation,
            physicsClientId=self.client,
        )
        pybullet.changeConstraint(constraint, maxForce=1e4, physicsClientId=self.client)
        self._attachments[gripper] = (obj, constraint)

    def detach(self, gripper: str) -> None:
        """Remove ``gripper``'s fixed attachment, if any."""
        attachment = self._attachments.pop(gripper, None)
        if attachment is not None:
            pybullet.removeConstraint(attachment[1], physicsClientId=self.client)

    def attached(self, gripper: str) -> str | None:
        """The object ``gripper`` holds by a fixed attachment, or None."""
        attachment = self._attachments.get(gripper)
        return attachment[0] if attachment else None

    def _gripper(self, name: str) -> _Gripper:
        if name not in self._grippers:
            raise SimulationError(
                f"no gripper `{name}` (grippers: {', '.join(self._grippers) or 'none'})"
            )
        return self._grippers[name]

    # ------------------------------------------------------------------ lifetime

    def close(self) -> None:
        """Disconnect the PyBullet client (the simulation is unusable afterwards)."""
        if self.client is not None and pybullet.isConnected(self.client):
            pybullet.disconnect(self.client)

    def __enter__(self) -> Simulation:  # noqa: PYI034 (typing.Self needs Python 3.11)
        return self

    def __exit__(self, *exc) -> None:
        self.close()
