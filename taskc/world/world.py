"""The World: one Pinocchio model of robots and objects, its geometry and its collision checker.

Configuration layout: ``q`` is the Pinocchio configuration of the assembled model
(robots' joints in spec order, then one free-flyer per object:
``[x, y, z, qx, qy, qz, qw]``). ``World.q_names[i]`` names each coordinate.
Locked joints (``robots[].locked_joints``) stay in ``q`` at their value; planning
and projection never move them (:attr:`World.active_v`).

A floating-base robot (``base: floating``) starts with its free-flyer root
(``"<robot>/root_joint"``: 7 coordinates in ``q``, 6 in ``v``, the LOCAL twist of its
base link) at ``base_pose``. Its sampling bounds (:class:`BaseInfo`): the base position
within :data:`BASE_POSITION_RANGE` of ``base_pose``, or within the spec's ``base_bounds``
(also the position limits the projector clamps to), its orientation within :data:`BASE_TILT` (rotation vector,
per axis) of ``base_pose``'s, as a unit quaternion; velocity limits
:data:`BASE_VELOCITY` (linear, angular). Its feet are :class:`~taskc.world.feet.FootInfo`.
:attr:`World.robot_q` and :attr:`World.robot_joint_names` list a robot's joints (what its
encoders measure), not its floating base.

A mobile-base robot (``base: planar``) has a planar root (``"<robot>/root_joint"``, as HPP's
``rootJointType='planar'``): ``q = (x, y, cos yaw, sin yaw)``, ``v = (vx, vy, wz)`` in the
base frame, the planar joint at height ``base_pose.z`` (:class:`PlanarBaseInfo`). Its x and y
limits are ``base_bounds`` (default ``base_pose`` +- :data:`PLANAR_RANGE`), its yaw is
unbounded: sampled uniformly, and wrapped by Pinocchio's ``difference``/``interpolate``, which
every distance, path and timing goes through. Velocity limits :data:`PLANAR_VELOCITY`. Unlike a
floating base, it is one of the robot's joints: its four coordinates are in :attr:`World.robot_q`
and named ``root_joint:x``, ``:y``, ``:cos``, ``:sin`` in :attr:`World.robot_joint_names`
(a continuous joint's two coordinates are ``<joint>:cos``, ``:sin``). With ``base_locked`` the
base is held at ``base_pose`` like a locked joint (HPP's ``lockPlanarJoint``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from taskc.errors import WorldError
from taskc.spec.loader import SpecDocument, load_spec
from taskc.spec.models import Spec
from taskc.spec.resolve import resolve_path
from taskc.world.build import SurfaceGeometry, assemble, se3_from_pose
from taskc.world.collision import RobotMotion, select_pairs
from taskc.world.feet import FootInfo, foot_info

#: Metres, per axis (x, y, z): lower and upper offsets of a floating base's position from its base_pose.
BASE_POSITION_RANGE = (np.array([-0.25, -0.25, -0.35]), np.array([0.25, 0.25, 0.15]))
#: Radians, per axis of the rotation vector: how far a floating base's sampled orientation turns from
#: its base_pose's (a legged robot standing on its feet leans, it does not somersault).
BASE_TILT = np.array([0.25, 0.25, 0.5])
#: Velocity limits of a floating base: m/s (linear), rad/s (angular).
BASE_VELOCITY = (0.2, 0.5)
#: Metres: default x and y limits of a planar base around its base_pose (``base_bounds`` replaces them).
PLANAR_RANGE = 2.0
#: Velocity limits of a planar base: m/s (vx, vy), rad/s (yaw rate).
PLANAR_VELOCITY = (0.5, 1.0)


@dataclass(frozen=True)
class GripperInfo:
    name: str  # "<robot>/<gripper>", or "<object>/<gripper>" for an object's (a magnet)
    robot: str  # "" for an object's gripper
    frame_id: int
    clearance: float
    body_geometries: tuple[int, ...]  # collision geometry indices of the gripper's own bodies
    object: str | None = None  # the object an object's gripper sits on


@dataclass(frozen=True)
class HandleInfo:
    name: str  # "<object>/<handle>"
    object: str
    frame_id: int
    clearance: float
    approach_axis: np.ndarray
    mask: tuple[bool, ...]


@dataclass(frozen=True)
class ObjectInfo:
    name: str
    joint_id: int
    q_slice: slice  # 7 coordinates: position then quaternion xyzw
    v_slice: slice  # 6 coordinates
    frame_id: int  # "<object>/base_link"
    geometries: tuple[int, ...]
    surfaces: tuple[str, ...]


@dataclass(frozen=True)
class BaseInfo:
    """The free-flyer root of a floating-base robot and its initial pose (``base_pose``)."""

    robot: str
    joint_id: int
    q_slice: slice  # 7 coordinates: position then quaternion xyzw
    v_slice: slice  # 6 coordinates: LOCAL twist of the base
    initial: pin.SE3


@dataclass(frozen=True)
class PlanarBaseInfo:
    """The planar root of a mobile-base robot: ``q = (x, y, cos yaw, sin yaw)`` at ``q_slice``,
    ``v = (vx, vy, wz)`` (base frame) at ``v_slice``; ``initial`` is its value at ``base_pose``."""

    robot: str
    joint_id: int
    q_slice: slice
    v_slice: slice
    initial: np.ndarray
    locked: bool


@dataclass(frozen=True)
class WorldData:
    """Scratch buffers of one consumer of a :class:`World` (from :meth:`World.new_data`).

    Pinocchio and coal write their results into these, not into the model: ``data``
    (``pin.Data``) receives joint and frame placements and Jacobians, ``collision_data``
    (``pin.GeometryData``) geometry placements, collision and distance results and which
    collision pairs are active. Two consumers sharing one buffer (two planners in two
    threads, a planner and a checker, a validator that deactivates pairs and a plain
    check) overwrite each other's results, so each consumer takes its own; the model and
    the geometry model are only read and are shared.
    """

    data: pin.Data
    collision_data: pin.GeometryData


@dataclass
class World:
    """Everything taskc knows about the scene, built once from a spec (see :func:`build_world`)."""

    document: SpecDocument
    model: pin.Model
    collision_model: pin.GeometryModel
    visual_model: pin.GeometryModel
    grippers: dict[str, GripperInfo]
    handles: dict[str, HandleInfo]
    objects: dict[str, ObjectInfo]
    surfaces: dict[str, SurfaceGeometry]
    q_names: list[str]
    locked_q: dict[int, float]
    active_v: np.ndarray  # bool mask over v: coordinates the planner may move
    lower: np.ndarray  # sampling bounds over q (objects: workspace box)
    upper: np.ndarray
    pair_report: dict[str, int]
    robot_q: dict[str, np.ndarray]  # robot name -> q indices of its joints (a floating base's: in bases)
    robot_joint_names: dict[str, list[str]] = field(default_factory=dict)
    bases: dict[str, BaseInfo] = field(default_factory=dict)  # floating-base robots, by name
    feet: dict[str, FootInfo] = field(default_factory=dict)  # "<robot>/<link>" -> foot
    planar_bases: dict[str, PlanarBaseInfo] = field(default_factory=dict)  # mobile-base robots, by name
    data: pin.Data = field(init=False)
    collision_data: pin.GeometryData = field(init=False)
    limited: np.ndarray = field(init=False)
    #: q indices of the legs (the joints between a floating base and its feet) and their initial values
    stance_q: np.ndarray = field(init=False)
    stance_values: np.ndarray = field(init=False)
    #: q index of the (cos, sin) pair of each planar base and continuous robot joint
    unit_complex_q: list[int] = field(init=False)
    #: joint limits the planner keeps (sampling, projection): the model's, each unlocked revolute
    #: robot joint's pulled in by ``planner.joint_limit_margin`` (see :func:`planning_limits`)
    planning_lower: np.ndarray = field(init=False)
    planning_upper: np.ndarray = field(init=False)

    @property
    def spec(self) -> Spec:
        return self.document.spec

    @property
    def spec_path(self) -> Path:
        return self.document.path

    def __post_init__(self):
        self.data = self.model.createData()
        self.collision_data = pin.GeometryData(self.collision_model)
        #: q coordinates with finite joint limits (continuous joints have none)
        self.limited = np.isfinite(self.model.lowerPositionLimit) & np.isfinite(self.model.upperPositionLimit)
        self.stance_q = _leg_coordinates(self.model, self.bases, self.feet)
        self.unit_complex_q = _unit_complex_coordinates(self.model, self.objects)
        self.stance_values = self.initial_configuration()[self.stance_q] if len(self.stance_q) else np.zeros(0)
        self.planning_lower, self.planning_upper = planning_limits(self)
        inside = np.isfinite(self.planning_lower) & np.isfinite(self.planning_upper)
        self.lower[inside] = np.maximum(self.lower[inside], self.planning_lower[inside])
        self.upper[inside] = np.minimum(self.upper[inside], self.planning_upper[inside])

    def new_data(self) -> WorldData:
        """Fresh scratch buffers (kinematics and geometry data) owned by the caller.

        Every collision pair of the world is active in the new ``collision_data``. The
        world's own :attr:`data` and :attr:`collision_data` serve its convenience methods
        (:meth:`forward`, :meth:`is_collision_free`...) and are not thread-safe: a planner,
        a validator or a checker keeps a :class:`WorldData` of its own.
        """
        return WorldData(self.model.createData(), pin.GeometryData(self.collision_model))

    # ------------------------------------------------------------------ kinematics

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    def forward(self, q: np.ndarray) -> pin.Data:
        """Forward kinematics of every joint and frame at ``q`` (updates and returns :attr:`data`)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data

    def frame_id(self, name: str) -> int:
        """The frame of an object (its free-flyer's body frame), a contact surface or any other named frame."""
        if name in self.objects:
            return self.objects[name].frame_id
        if name in self.surfaces:
            return self.surfaces[name].frame_id
        return self.model.getFrameId(name)

    def frame_pose(self, q: np.ndarray, frame: str | int) -> pin.SE3:
        """World pose ``T_world_frame`` of a frame (by name or id) at ``q``."""
        frame_id = frame if isinstance(frame, int) else self.model.getFrameId(frame)
        self.forward(q)
        return pin.SE3(self.data.oMf[frame_id])

    def object_pose(self, q: np.ndarray, name: str) -> pin.SE3:
        """``T_world_object`` read directly from the object's free-flyer coordinates."""
        return pin.XYZQUATToSE3(q[self.objects[name].q_slice])

    def set_object_pose(self, q: np.ndarray, name: str, pose: pin.SE3) -> None:
        q[self.objects[name].q_slice] = pin.SE3ToXYZQUAT(pose)

    # ------------------------------------------------------------------ sampling

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A uniform sample over joint limits and the objects' workspace box; locked joints at their value.

        Objects' quaternions are uniform on SO(3) (normalized Gaussian); a floating base's is
        ``R_base_pose · exp3(u)``, ``u`` uniform in ``[-BASE_TILT, BASE_TILT]`` (a unit quaternion).
        The angle of a planar base or of a continuous joint is uniform in ``[-pi, pi]``, written
        as its unit complex number ``(cos, sin)``.
        The legs of a floating-base robot (:attr:`stance_q`) are not sampled but set to their
        initial values: with the feet fixed, the base pose determines them, and Newton
        projection solves them from the standing posture where it fails from most uniform
        samples. Deterministic for a given ``rng``.
        """
        q = rng.uniform(self.lower, self.upper)
        for info in self.objects.values():
            quaternion = rng.normal(size=4)
            q[info.q_slice.start + 3: info.q_slice.stop] = quaternion / np.linalg.norm(quaternion)
        for base in self.bases.values():
            rotation = base.initial.rotation @ pin.exp3(rng.uniform(-BASE_TILT, BASE_TILT))
            q[base.q_slice.start + 3: base.q_slice.stop] = pin.Quaternion(rotation).coeffs()
        for start in self.unit_complex_q:
            angle = rng.uniform(-np.pi, np.pi)
            q[start:start + 2] = np.cos(angle), np.sin(angle)
        q[self.stance_q] = self.stance_values
        for index, value in self.locked_q.items():
            q[index] = value
        return q

    def clamp(self, q: np.ndarray) -> np.ndarray:
        """``q`` clipped to joint limits (objects are not clipped), quaternions and the (cos, sin) of planar
        bases and continuous joints normalized."""
        q = q.copy()
        limited = self.limited
        q[limited] = np.clip(q[limited], self.model.lowerPositionLimit[limited], self.model.upperPositionLimit[limited])
        for info in list(self.objects.values()) + list(self.bases.values()):
            quaternion = q[info.q_slice.start + 3: info.q_slice.stop]
            q[info.q_slice.start + 3: info.q_slice.stop] = quaternion / np.linalg.norm(quaternion)
        return self.normalize_unit_complex(q)

    def normalize_unit_complex(self, q: np.ndarray) -> np.ndarray:
        """``q`` with the (cos, sin) of every planar base and continuous joint scaled back to norm 1, in
        place (a perturbation added to the robots' coordinates leaves them off the circle)."""
        for start in self.unit_complex_q:
            q[start:start + 2] /= np.linalg.norm(q[start:start + 2])
        return q

    def within_limits(self, q: np.ndarray, tolerance: float = 1e-9) -> bool:
        lower, upper, limited = self.model.lowerPositionLimit, self.model.upperPositionLimit, self.limited
        return bool(np.all(q[limited] >= lower[limited] - tolerance)
                    and np.all(q[limited] <= upper[limited] + tolerance))

    # ------------------------------------------------------------------ collision

    def update_geometry(self, q: np.ndarray, scratch: WorldData | None = None) -> None:
        """Geometry placements at ``q``, written to ``scratch`` (default: the world's own data)."""
        scratch = scratch or WorldData(self.data, self.collision_data)
        pin.updateGeometryPlacements(self.model, scratch.data, self.collision_model, scratch.collision_data, q)

    def is_collision_free(self, q: np.ndarray, scratch: WorldData | None = None) -> bool:
        """True when no kept collision pair collides at ``q`` (stops at the first collision)."""
        scratch = scratch or WorldData(self.data, self.collision_data)
        self.update_geometry(q, scratch)
        return not pin.computeCollisions(self.collision_model, scratch.collision_data, True)

    def colliding_pairs(self, q: np.ndarray, scratch: WorldData | None = None) -> list[tuple[str, str]]:
        """Names of every colliding geometry pair at ``q``, for error messages."""
        scratch = scratch or WorldData(self.data, self.collision_data)
        self.update_geometry(q, scratch)
        pin.computeCollisions(self.collision_model, scratch.collision_data, False)
        names = self.collision_model.geometryObjects
        return [
            (names[pair.first].name, names[pair.second].name)
            for pair, result in zip(self.collision_model.collisionPairs, scratch.collision_data.collisionResults,
                                    strict=True)
            if result.isCollision()
        ]

    # ------------------------------------------------------------------ configurations

    def initial_configuration(self) -> np.ndarray:
        """The task's initial configuration as given in the spec (not yet projected on a state)."""
        q = pin.neutral(self.model)
        lower, upper, limited = self.model.lowerPositionLimit, self.model.upperPositionLimit, self.limited
        q[limited] = np.clip(0.0, lower[limited], upper[limited])
        for start in self.unit_complex_q:  # continuous joints at angle 0
            q[start:start + 2] = 1.0, 0.0
        for base in self.bases.values():
            q[base.q_slice] = pin.SE3ToXYZQUAT(base.initial)
        for planar in self.planar_bases.values():
            q[planar.q_slice] = planar.initial
        for robot in self.spec.robots:
            for joint, value in self.spec.task.initial.robots.get(robot.name, {}).items():
                q[self.joint_q_index(robot.name, joint)] = value
        for name, placement in self.spec.task.initial.objects.items():
            self.set_object_pose(q, name, se3_from_pose(placement.pose))
        for index, value in self.locked_q.items():
            q[index] = value
        return q

    def goal_object_poses(self) -> dict[str, pin.SE3]:
        return {name: se3_from_pose(p.pose) for name, p in self.spec.task.goal.objects.items()}

    def joint_q_index(self, robot: str, joint: str) -> int:
        name = f"{robot}/{joint}"
        if not self.model.existJointName(name):
            raise WorldError(f"robot `{robot}` has no joint `{joint}`")
        joint_id = self.model.getJointId(name)
        if self.model.nqs[joint_id] != 1:
            raise WorldError(f"joint `{name}` is not a 1-DoF joint")
        return self.model.idx_qs[joint_id]


#: Suffixes of multi-coordinate joints' coordinates, by Pinocchio joint kind: a free-flyer's in q
#: (position, quaternion xyzw) and v (LOCAL twist), a planar joint's, a continuous joint's.
_SUFFIXES_Q = {"JointModelFreeFlyer": ["x", "y", "z", "qx", "qy", "qz", "qw"],
               "JointModelPlanar": ["x", "y", "cos", "sin"]}
_SUFFIXES_V = {"JointModelFreeFlyer": ["vx", "vy", "vz", "wx", "wy", "wz"],
               "JointModelPlanar": ["vx", "vy", "wz"]}
_CONTINUOUS_Q = ["cos", "sin"]


def _suffixes(model: pin.Model, joint: int, count: int, table: dict[str, list[str]]) -> list[str]:
    kind = model.joints[joint].shortname()
    if kind in table:
        return table[kind]
    if count == 2 and table is _SUFFIXES_Q:  # a continuous joint (JointModelRUB*): unit complex number
        return _CONTINUOUS_Q
    return [str(i) for i in range(count)]


def _coordinate_names(model: pin.Model, starts, counts, size: int, table: dict[str, list[str]]) -> list[str]:
    """One name per coordinate: the joint's name, suffixed ``:x``... for multi-coordinate joints."""
    names = [""] * size
    for j in range(1, model.njoints):
        start, count = starts[j], counts[j]
        if count == 1:
            names[start] = model.names[j]
        else:
            for i, suffix in enumerate(_suffixes(model, j, count, table)):
                names[start + i] = f"{model.names[j]}:{suffix}"
    return names


def _q_names(model: pin.Model) -> list[str]:
    return _coordinate_names(model, model.idx_qs, model.nqs, model.nq, _SUFFIXES_Q)


def v_names(model: pin.Model) -> list[str]:
    """Names of the velocity coordinates (a free-flyer's twist is in its LOCAL frame)."""
    return _coordinate_names(model, model.idx_vs, model.nvs, model.nv, _SUFFIXES_V)


def _workspace_bounds(spec: Spec) -> tuple[np.ndarray, np.ndarray]:
    """Box over which object positions are sampled: environment surfaces and initial/goal poses, padded."""
    points = [np.array(v) for s in spec.environment.contact_surfaces for v in s.polygon]
    points += [np.array(p.pose.position) for p in spec.task.initial.objects.values()]
    points += [np.array(p.pose.position) for p in spec.task.goal.objects.values()]
    points += [np.array(r.base_pose.position) for r in spec.robots]
    cloud = np.array(points)
    return cloud.min(axis=0) - np.array([0.3, 0.3, 0.1]), cloud.max(axis=0) + np.array([0.3, 0.3, 1.0])


def build_world(source: SpecDocument | str | Path) -> World:
    """Build the :class:`World` of a spec document (or spec file path)."""
    document = source if isinstance(source, SpecDocument) else load_spec(source)
    spec, base_dir = document.spec, document.base_dir
    assembled = assemble(spec, base_dir)
    model, collision = assembled.model, assembled.collision
    grippers, robot_q, robot_joint_names, locked_q = _robot_parts(spec, model, collision)
    handles, objects = _object_parts(spec, model, collision)
    grippers.update({f"{o.name}/{g.name}": GripperInfo(f"{o.name}/{g.name}", "", model.getFrameId(f"{o.name}/{g.name}"),
                                                       g.clearance, (), o.name)
                     for o in spec.objects for g in o.grippers})  # after the robots': their indices stay
    bases, feet = _legged_parts(document, model, collision)
    planar_bases = _planar_parts(spec, model)
    for planar in planar_bases.values():
        if planar.locked:
            locked_q.update(zip(range(planar.q_slice.start, planar.q_slice.stop), planar.initial, strict=True))
    pairs, report = _collision_pairs(document, assembled, _robot_motion(model, locked_q, planar_bases))
    kept = set(pairs)
    present = [(pair.first, pair.second) for pair in collision.collisionPairs]
    for a, b in present:  # pin.appendModel paired the geometries of every two models it joined
        if (a, b) not in kept:
            collision.removeCollisionPair(pin.CollisionPair(a, b))
    for a, b in pairs:
        collision.addCollisionPair(pin.CollisionPair(a, b))
    lower, upper = _sampling_bounds(spec, model, objects)
    return World(
        document=document, model=model, collision_model=collision,
        visual_model=assembled.visual, grippers=grippers, handles=handles, objects=objects,
        surfaces=assembled.surfaces, q_names=_q_names(model), locked_q=locked_q,
        active_v=_active_velocities(model, locked_q),
        lower=lower, upper=upper, pair_report=report, robot_q=robot_q, robot_joint_names=robot_joint_names,
        bases=bases, feet=feet, planar_bases=planar_bases,
    )


def _robot_motion(model: pin.Model, locked_q: dict[int, float], planar: dict[str, PlanarBaseInfo]) -> RobotMotion:
    """The locked joints (at their values in ``q``) and the unlocked planar bases' x-y boxes."""
    q = pin.neutral(model)
    for index, value in locked_q.items():
        q[index] = value
    locked = {j for j in range(1, model.njoints) if model.nqs[j] == 1 and model.idx_qs[j] in locked_q}
    locked |= {base.joint_id for base in planar.values() if base.locked}
    boxes = {base.joint_id: (model.lowerPositionLimit[base.q_slice][:2].copy(),
                             model.upperPositionLimit[base.q_slice][:2].copy())
             for base in planar.values() if not base.locked}
    return RobotMotion(q, frozenset(locked), boxes)


def _collision_pairs(document: SpecDocument, assembled, motion: RobotMotion
                     ) -> tuple[list[tuple[int, int]], dict[str, int]]:
    """The kept collision pairs (geometry indices) and why the others were dropped."""
    srdf_paths, urdf_texts = {}, {}
    for robot in document.spec.robots:
        srdf_paths[robot.name] = (resolve_path(robot.srdf, document.base_dir, robot.package_dirs, "SRDF")
                                  if robot.srdf else None)
        urdf_texts[robot.name] = assembled.urdf_paths[robot.name].read_text()
    return select_pairs(assembled, srdf_paths, urdf_texts, motion)


def _robot_parts(spec: Spec, model: pin.Model, collision: pin.GeometryModel):
    """Grippers, each robot's q indices and joint names, and the locked coordinates (q index -> value)."""
    geometry_by_link: dict[str, list[int]] = {}
    for index, obj in enumerate(collision.geometryObjects):
        geometry_by_link.setdefault(model.frames[obj.parentFrame].name, []).append(index)
    grippers, robot_q, robot_joint_names, locked_q = {}, {}, {}, {}
    for robot in spec.robots:
        for gripper in robot.grippers:
            name = f"{robot.name}/{gripper.name}"
            bodies = tuple(g for link in gripper.bodies for g in geometry_by_link.get(f"{robot.name}/{link}", []))
            grippers[name] = GripperInfo(name, robot.name, model.getFrameId(name), gripper.clearance, bodies)
        root = f"{robot.name}/root_joint" if robot.base == "floating" else None  # in World.bases instead
        joints = [j for j in range(1, model.njoints)
                  if model.names[j].startswith(f"{robot.name}/") and model.names[j] != root]
        robot_q[robot.name] = np.array([model.idx_qs[j] + k for j in joints for k in range(model.nqs[j])], dtype=int)
        names = _q_names(model)  # one per coordinate: a planar base's and a continuous joint's are suffixed
        robot_joint_names[robot.name] = [names[i][len(robot.name) + 1:] for i in robot_q[robot.name]]
        for joint, value in robot.locked_joints.items():
            joint_id = model.getJointId(f"{robot.name}/{joint}")
            if joint_id >= model.njoints:
                raise WorldError(f"robot `{robot.name}`: locked joint `{joint}` does not exist")
            locked_q[model.idx_qs[joint_id]] = float(value)
    return grippers, robot_q, robot_joint_names, locked_q


def _object_parts(spec: Spec, model: pin.Model, collision: pin.GeometryModel):
    """Handles and objects (free-flyer coordinates, body frame, geometries, surfaces)."""
    handles, objects = {}, {}
    for obj in spec.objects:
        for handle in obj.handles:
            name = f"{obj.name}/{handle.name}"
            handles[name] = HandleInfo(name, obj.name, model.getFrameId(name), handle.clearance,
                                       np.array(handle.approach_axis, dtype=float), tuple(handle.mask))
        joint_id = model.getJointId(f"{obj.name}/root_joint")
        geometries = tuple(i for i, g in enumerate(collision.geometryObjects) if g.parentJoint == joint_id)
        objects[obj.name] = ObjectInfo(
            obj.name, joint_id,
            slice(model.idx_qs[joint_id], model.idx_qs[joint_id] + 7),
            slice(model.idx_vs[joint_id], model.idx_vs[joint_id] + 6),
            model.getFrameId(f"{obj.name}/base_link"), geometries,
            tuple(f"{obj.name}/{s.name}" for s in obj.contact_surfaces),
        )
    return handles, objects


def _legged_parts(document: SpecDocument, model: pin.Model, collision: pin.GeometryModel):
    """Floating bases (their bounds written into the model's position and velocity limits) and feet."""
    bases, feet = {}, {}
    for index, robot in enumerate(document.spec.robots):
        if robot.base != "floating":
            continue
        joint_id = model.getJointId(f"{robot.name}/root_joint")
        q_start, v_start = model.idx_qs[joint_id], model.idx_vs[joint_id]
        initial = se3_from_pose(robot.base_pose)
        bases[robot.name] = BaseInfo(robot.name, joint_id, slice(q_start, q_start + 7),
                                     slice(v_start, v_start + 6), initial)
        low, high = BASE_POSITION_RANGE
        low, high = (initial.translation + low, initial.translation + high) if robot.base_bounds is None \
            else np.array(robot.base_bounds, dtype=float).T
        model.lowerPositionLimit[q_start:q_start + 3] = low
        model.upperPositionLimit[q_start:q_start + 3] = high
        model.lowerPositionLimit[q_start + 3:q_start + 7] = -1.0
        model.upperPositionLimit[q_start + 3:q_start + 7] = 1.0
        model.velocityLimit[v_start:v_start + 3] = BASE_VELOCITY[0]
        model.velocityLimit[v_start + 3:v_start + 6] = BASE_VELOCITY[1]
        for f, link in enumerate(robot.feet):
            try:
                foot = foot_info(robot.name, link, model, collision)
            except WorldError as error:
                raise WorldError(f"{document.location(('robots', index, 'feet', f))}: {error}") from None
            feet[foot.name] = foot
    return bases, feet


def _planar_parts(spec: Spec, model: pin.Model) -> dict[str, PlanarBaseInfo]:
    """Planar bases, their x, y limits (``base_bounds``, else ``base_pose`` +- :data:`PLANAR_RANGE`),
    unit-complex limits and velocity limits written into the model."""
    bases = {}
    for robot in spec.robots:
        if robot.base != "planar":
            continue
        joint_id = model.getJointId(f"{robot.name}/root_joint")
        q_start, v_start = model.idx_qs[joint_id], model.idx_vs[joint_id]
        pose = se3_from_pose(robot.base_pose)
        yaw = float(np.arctan2(pose.rotation[1, 0], pose.rotation[0, 0]))
        initial = np.array([pose.translation[0], pose.translation[1], np.cos(yaw), np.sin(yaw)])
        if robot.base_bounds is None:
            low, high = initial[:2] - PLANAR_RANGE, initial[:2] + PLANAR_RANGE
        else:
            low, high = np.array(robot.base_bounds, dtype=float)[:2].T
        model.lowerPositionLimit[q_start:q_start + 4] = [*low, -1.0, -1.0]
        model.upperPositionLimit[q_start:q_start + 4] = [*high, 1.0, 1.0]
        model.velocityLimit[v_start:v_start + 2] = PLANAR_VELOCITY[0]
        model.velocityLimit[v_start + 2] = PLANAR_VELOCITY[1]
        bases[robot.name] = PlanarBaseInfo(robot.name, joint_id, slice(q_start, q_start + 4),
                                           slice(v_start, v_start + 3), initial, robot.base_locked)
    return bases


def _unit_complex_coordinates(model: pin.Model, objects: dict[str, ObjectInfo]) -> list[int]:
    """q index of the (cos, sin) pair of every planar and continuous joint (objects excluded)."""
    object_joints = {info.joint_id for info in objects.values()}
    out = []
    for j in range(1, model.njoints):
        kind = model.joints[j].shortname()
        if j in object_joints:
            continue
        if kind == "JointModelPlanar":
            out.append(int(model.idx_qs[j]) + 2)
        elif kind.startswith(("JointModelRUB", "JointModelRevoluteUnbounded")):
            out.append(int(model.idx_qs[j]))
    return out


def planning_limits(world: World) -> tuple[np.ndarray, np.ndarray]:
    """Joint limits over q for planning: ``[lower + m_i, upper - m_i]`` on every unlocked revolute
    robot joint, the model's limits elsewhere.

    ``m_i = min(m, (upper - lower) / 4, d_i)`` with ``m`` the spec's ``planner.joint_limit_margin``
    and ``d_i`` the initial configuration's distance to the nearer limit, so the initial
    configuration always lies inside. A plan kept off its limits leaves a controller that
    corrects an object's pose (visual servoing) room to move every joint.
    """
    model = world.model
    lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    margin = world.spec.planner.joint_limit_margin
    if margin <= 0.0:
        return lower, upper
    robot = {int(i) for indices in world.robot_q.values() for i in np.atleast_1d(indices)}
    q0 = world.initial_configuration()
    for j in range(1, model.njoints):
        i, kind = model.idx_qs[j], model.joints[j].shortname()
        if model.nqs[j] != 1 or i not in robot or i in world.locked_q or not kind.startswith("JointModelR"):
            continue
        if not (np.isfinite(lower[i]) and np.isfinite(upper[i])):
            continue
        m = min(margin, (upper[i] - lower[i]) / 4, max(0.0, min(q0[i] - lower[i], upper[i] - q0[i])))
        lower[i], upper[i] = lower[i] + m, upper[i] - m
    return lower, upper


def _leg_coordinates(model: pin.Model, bases: dict[str, BaseInfo], feet: dict[str, FootInfo]) -> np.ndarray:
    """q indices of the 1-DoF joints on the chains from each floating base to its feet (sorted)."""
    roots = {base.joint_id for base in bases.values()}
    indices = set()
    for foot in feet.values():
        joint = model.frames[foot.frame_id].parentJoint
        while joint not in roots and joint != 0:
            if model.nqs[joint] == 1:
                indices.add(int(model.idx_qs[joint]))
            joint = model.parents[joint]
    return np.array(sorted(indices), dtype=int)


def _sampling_bounds(spec: Spec, model: pin.Model, objects: dict[str, ObjectInfo]):
    """Bounds over q for sampling: joint limits, the workspace box for object positions, [-1, 1] quaternions."""
    lower = model.lowerPositionLimit.copy()
    upper = model.upperPositionLimit.copy()
    box_low, box_high = _workspace_bounds(spec)
    for info in objects.values():
        lower[info.q_slice.start: info.q_slice.start + 3] = box_low
        upper[info.q_slice.start: info.q_slice.start + 3] = box_high
        lower[info.q_slice.start + 3: info.q_slice.stop] = -1.0
        upper[info.q_slice.start + 3: info.q_slice.stop] = 1.0
    unbounded = ~(np.isfinite(lower) & np.isfinite(upper))
    lower[unbounded], upper[unbounded] = -np.pi, np.pi  # continuous joints
    return lower, upper


def _active_velocities(model: pin.Model, locked_q: dict[int, float]) -> np.ndarray:
    """Mask over v of the coordinates the planner may move (every one but the locked joints': a locked
    planar base locks its three)."""
    active_v = np.ones(model.nv, dtype=bool)
    for q_index in locked_q:
        joint_id = next((j for j in range(1, model.njoints) if model.idx_qs[j] == q_index), None)
        if joint_id is not None:  # None: a locked planar base's y, cos, sin (its x locks the joint)
            active_v[model.idx_vs[joint_id]:model.idx_vs[joint_id] + model.nvs[joint_id]] = False
    return active_v
