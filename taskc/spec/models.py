"""Typed model of a taskc spec (the YAML a user writes).

Conventions, everywhere in taskc:

* SI units (metres, radians, kilograms, seconds).
* Quaternions are ``[x, y, z, w]`` as in Pinocchio and PyBullet.
* A :class:`Pose` ``T_parent_child`` gives the child frame in its parent frame:
  a point ``p_child`` maps to ``p_parent = R @ p_child + position``.
* Names are scoped like HPP's: a gripper is ``"<robot>/<gripper>"``, a handle
  ``"<object>/<handle>"``, an object surface ``"<object>/<surface>"``, an
  environment surface ``"env/<surface>"``.

The models only check what one field can know about itself (types, ranges,
shapes). Checks that need the whole document or the URDF live in
:mod:`taskc.spec.crosscheck`.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

SPEC_VERSION = 1

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Quat = Annotated[list[float], Field(min_length=4, max_length=4)]
Name = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_\-]*$", min_length=1, max_length=64)]
JointRange = Annotated[list[float], Field(min_length=2, max_length=2)]


class StrictModel(BaseModel):
    """Base of every spec model: unknown keys are errors, numbers are finite (no NaN, no inf)."""

    model_config = ConfigDict(extra="forbid", validate_default=True, frozen=False, allow_inf_nan=False)


class Pose(StrictModel):
    """A rigid transform: ``position`` (m) and ``orientation`` as quaternion [x, y, z, w].

    Instead of ``orientation`` one may give ``rpy`` (roll, pitch, yaw in rad,
    URDF convention R = Rz(yaw) Ry(pitch) Rx(roll)). A quaternion that is not
    unit is normalized (with a warning from ``taskc validate``); a zero one is an error.
    """

    position: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    orientation: Quat | None = Field(default=None, description="Quaternion [x, y, z, w].")
    rpy: Vec3 | None = Field(default=None, description="Roll, pitch, yaw (rad), instead of orientation.")

    @field_validator("orientation")
    @classmethod
    def _non_zero(cls, v):
        if v is not None and math.sqrt(sum(c * c for c in v)) < 1e-9:
            raise ValueError("`orientation` is a zero quaternion; identity is [0, 0, 0, 1]")
        return v

    @model_validator(mode="after")
    def _one_rotation(self):
        if self.orientation is not None and self.rpy is not None:
            raise ValueError("give either `orientation` or `rpy`, not both")
        return self

    def quaternion(self) -> list[float]:
        """Unit quaternion [x, y, z, w] of this pose."""
        if self.rpy is not None:
            roll, pitch, yaw = self.rpy
            cr, sr = math.cos(roll / 2), math.sin(roll / 2)
            cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
            cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
            return [
                sr * cp * cy - cr * sp * sy,
                cr * sp * cy + sr * cp * sy,
                cr * cp * sy - sr * sp * cy,
                cr * cp * cy + sr * sp * sy,
            ]
        if self.orientation is None:
            return [0.0, 0.0, 0.0, 1.0]
        norm = math.sqrt(sum(c * c for c in self.orientation))
        return [c / norm for c in self.orientation]


IDENTITY = Pose()


# --------------------------------------------------------------------------- shapes


class BoxShape(StrictModel):
    type: Literal["box"]
    size: Vec3 = Field(description="Full edge lengths along x, y, z (m).")

    @field_validator("size")
    @classmethod
    def _positive(cls, v):
        if any(s <= 0 for s in v):
            raise ValueError("box sizes must be > 0")
        return v


class CylinderShape(StrictModel):
    type: Literal["cylinder"]
    radius: float = Field(gt=0)
    length: float = Field(gt=0, description="Along the shape's z axis (m).")


class SphereShape(StrictModel):
    type: Literal["sphere"]
    radius: float = Field(gt=0)


class MeshShape(StrictModel):
    type: Literal["mesh"]
    file: str = Field(description="Mesh file (STL, OBJ, DAE), relative to the spec or package://.")
    scale: Vec3 = Field(default_factory=lambda: [1.0, 1.0, 1.0])


Shape = Annotated[BoxShape | CylinderShape | SphereShape | MeshShape, Field(discriminator="type")]


# --------------------------------------------------------------------------- robots


class Tag(StrictModel):
    """A square fiducial (AprilTag 36h11); ``size`` is the black edge (m).

    On an object its pose is in the object frame; on a gripper, in the gripper frame; on an
    obstacle, in the obstacle frame.
    """

    id: int = Field(ge=0, le=586)
    size: float = Field(gt=0)
    pose: Pose = Field(default_factory=Pose, description="Tag frame (z out of the face) in its parent frame "
                                                        "(the object's, the gripper's or the obstacle's).")


class GripperJoint(StrictModel):
    """A finger joint and its values when the gripper is open and closed."""

    joint: str
    open: float
    closed: float


class Gripper(StrictModel):
    """A gripper: a frame rigidly attached to a link of the robot.

    In a grasp the gripper frame coincides with the handle frame. ``bodies``
    are the links whose collision geometry belongs to the gripper itself (hand,
    fingers): only these are checked against the grasped object when pruning.
    ``tags`` let a camera that is not on the gripper's own link (another arm's, a
    head's) measure the gripper's pose, as visual servoing on eq. 7 needs.
    """

    name: Name
    link: str = Field(description="Robot link the gripper frame is attached to.")
    pose: Pose = Field(default_factory=Pose, description="Gripper frame in the link frame.")
    clearance: float = Field(default=0.05, ge=0, description="Pregrasp distance contributed by the gripper (m).")
    bodies: list[str] = Field(default_factory=list, description="Links whose collision bodies are the gripper's own.")
    joints: list[GripperJoint] = Field(default_factory=list, description="Finger joints with open/closed values.")
    tags: list[Tag] = Field(default_factory=list, description="Fiducials on the gripper (poses in the gripper frame).")


class ObjectGripper(StrictModel):
    """A gripper on an object (HPP's magnet on a construction-set part): a frame of the object,
    in its root link's frame, that a handle of another object can coincide with (an assembly).

    It has no actuator: the robots make its grasps by bringing the two objects together, and
    the grasp holds for as long as the graph's state says. It cannot grasp its own object.
    """

    name: Name
    pose: Pose = Field(default_factory=Pose, description="Gripper frame in the object frame.")
    clearance: float = Field(default=0.05, ge=0, description="Pregrasp distance contributed by the gripper (m).")


class Intrinsics(StrictModel):
    width: int = Field(gt=0)
    height: int = Field(gt=0)
    fx: float = Field(gt=0)
    fy: float = Field(gt=0)
    cx: float
    cy: float


class Camera(StrictModel):
    """A camera frame (OpenCV convention: z forward, x right, y down) on a robot link."""

    name: Name = "camera"
    link: str
    pose: Pose = Field(default_factory=Pose)
    intrinsics: Intrinsics = Field(
        default_factory=lambda: Intrinsics(width=640, height=480, fx=600.0, fy=600.0, cx=320.5, cy=239.5)
    )
    rate_hz: float = Field(default=30.0, gt=0)
    near: float = Field(default=0.05, gt=0)
    far: float = Field(default=3.0, gt=0)


class Robot(StrictModel):
    """A robot loaded from URDF, fixed at ``base_pose`` in the world.

    ``base: planar`` describes a mobile base: a planar joint (x, y, yaw about the world's z) at
    the root, its initial value ``base_pose`` (a yaw rotation only), planned like any joint within
    ``base_bounds`` ``[[x_min, x_max], [y_min, y_max]]`` (default ``base_pose`` +- 2 m), or held at
    ``base_pose`` with ``base_locked``.

    ``base: floating`` with ``feet`` describes a legged robot standing on the ground
    (``z = 0``): its base is a free-flyer starting at ``base_pose``; every state keeps its feet
    where they stand and its centre of mass over their support polygon (docs/humanoid.md).

    ``urdf`` is a path relative to the spec file, a ``package://pkg/...`` URI
    (resolved through ``package_dirs`` and ``ROS_PACKAGE_PATH``), or the short
    form ``pybullet_data:franka_panda/panda.urdf`` /
    ``example-robot-data:panda_description/urdf/panda.urdf``.
    """

    name: Name
    urdf: str
    srdf: str | None = Field(default=None, description="SRDF whose disabled collision pairs are used.")
    package_dirs: list[str] = Field(default_factory=list)
    base_pose: Pose = Field(default_factory=Pose)
    base: Literal["fixed", "floating", "planar"] = Field(
        default="fixed", description="`fixed`: bolted at base_pose; `floating`: a legged robot standing on its `feet`; "
                                     "`planar`: a mobile base moving on the ground (x, y, yaw: HPP's planar root "
                                     "joint), starting at base_pose.")
    base_locked: bool = Field(
        default=False,
        description="Planar base only: the base stays at base_pose in every state (HPP's lockPlanarJoint); its "
                    "coordinates stay in the robot's posture.")
    feet: list[str] = Field(
        default_factory=list,
        description="Floating base only: links in contact with the ground (kept fixed; the centre of mass stays "
                    "over their support polygon).")
    balance: Literal["fixed", "sliding"] = Field(
        default="fixed",
        description="Floating base only. `fixed`: the feet stay where they stand, the centre of mass over their "
                    "support polygon; `sliding` (HPP's sliding stability): the feet keep their relative pose and "
                    "may slide together on the ground (x, y, yaw), the centre of mass fixed relative to the "
                    "first foot.")
    base_bounds: Annotated[list[JointRange], Field(min_length=2, max_length=3)] | None = Field(
        default=None,
        description="Where a moving base's position is sampled and limited (m, world frame; HPP's setJointBounds "
                    "of root_joint). Floating: [[x_min, x_max], [y_min, y_max], [z_min, z_max]], default base_pose "
                    "+ [-0.25, 0.25] x [-0.25, 0.25] x [-0.35, 0.15]; planar: [[x_min, x_max], [y_min, y_max]].")
    grippers: list[Gripper] = Field(default_factory=list)
    camera: Camera | None = None
    locked_joints: dict[str, float] = Field(
        default_factory=dict, description="Joints held at a fixed value (e.g. fingers during planning)."
    )
    joint_limits: dict[str, JointRange] = Field(
        default_factory=dict,
        description="Position limits [lower, upper] (rad or m) the planner respects instead of the URDF's "
                    "(HPP's setJointBounds); every other joint keeps its URDF limits.")
    velocity_scale: float = Field(default=1.0, gt=0, le=1, description="Fraction of URDF velocity limits used.")
    acceleration_limit: float = Field(default=5.0, gt=0, description="Joint acceleration limit (rad/s² or m/s²).")


# --------------------------------------------------------------------------- objects


class Handle(StrictModel):
    """A handle: a frame on an object that a gripper frame can coincide with.

    Pregrasp puts the gripper at ``(gripper.clearance + clearance) * approach_axis``
    back from the handle: the handle frame in the gripper frame is the
    translation ``d * approach_axis``. ``mask`` selects which of the 6 relative
    pose coordinates (tx, ty, tz, rx, ry, rz, in the handle frame) the grasp constrains:
    ``[true, true, true, true, false, false]`` lets the object rotate freely about
    the handle's y and z axes.
    """

    name: Name
    pose: Pose = Field(default_factory=Pose, description="Handle frame in the object frame.")
    clearance: float = Field(default=0.02, ge=0)
    approach_axis: Vec3 = Field(default_factory=lambda: [1.0, 0.0, 0.0], description="In the handle frame.")
    mask: Annotated[list[bool], Field(min_length=6, max_length=6)] = Field(default_factory=lambda: [True] * 6)

    @field_validator("approach_axis")
    @classmethod
    def _unit_axis(cls, v):
        norm = math.sqrt(sum(c * c for c in v))
        if norm < 1e-9:
            raise ValueError("approach_axis must be a non-zero vector")
        return [c / norm for c in v]


class ContactSurface(StrictModel):
    """A convex planar polygon; its normal follows the right-hand rule of the vertex order.

    For an object surface the normal must point out of the object (e.g. -z for a
    bottom face); for an environment surface it points up, away from the support.
    """

    name: Name
    polygon: Annotated[list[Vec3], Field(min_length=3)] | None = Field(
        default=None, description="Vertices in the parent frame, in order.")
    polygons: Annotated[list[Annotated[list[Vec3], Field(min_length=3)]], Field(min_length=1)] | None = Field(
        default=None, description="Instead of `polygon`: several polygons, one surface (HPP: one contact); each "
                                  "becomes a surface `<name>_<k>` and a placement on any of them counts.")

    @model_validator(mode="after")
    def _one_polygon_key(self):
        if (self.polygon is None) == (self.polygons is None):
            raise ValueError("give exactly one of `polygon` or `polygons`")
        return self


class Friction(StrictModel):
    """Contact friction coefficients of a body, as the physics simulation applies them.

    PyBullet combines the two bodies of a contact by multiplying their ``lateral``
    coefficients; ``spinning`` and ``rolling`` (m: torque per unit normal force about
    the contact normal, resp. tangent) enter as ``a.spinning * b.lateral + a.lateral * b.spinning``.
    """

    lateral: float = Field(default=1.0, ge=0, description="Coulomb friction coefficient (dimensionless).")
    spinning: float = Field(default=0.001, ge=0, description="Torsional friction about the contact normal (m).")
    rolling: float = Field(default=0.0, ge=0, description="Rolling friction (m).")


def _check_principal_moments(moments: list[float] | None) -> list[float] | None:
    """Principal moments of inertia must be > 0 and each at most the sum of the other two."""
    if moments is None:
        return None
    if any(m <= 0 for m in moments):
        raise ValueError("principal moments of inertia must be > 0 (kg m^2)")
    total = sum(moments)
    if any(m > total - m + 1e-12 * total for m in moments):
        raise ValueError("principal moments of inertia violate the triangle inequality "
                         "(each must be at most the sum of the other two): no rigid body has them")
    return moments


class Object(StrictModel):
    """A movable rigid object: a URDF, or a primitive ``shape`` with a ``mass``.

    Physics (used by the simulation only): a shape's ``inertia`` defaults to that of a
    solid of uniform density (a mesh: the box of its bounds); a URDF object takes mass
    and inertia from its ``<inertial>``. ``friction`` defaults to :class:`Friction`'s
    values for a shape and to the URDF's own ``<contact>`` values for a URDF.
    """

    name: Name
    urdf: str | None = None
    package_dirs: list[str] = Field(
        default_factory=list, description="Where `package://` URIs of its URDF are looked up (relative to the spec).")
    srdf: str | None = Field(
        default=None, description="SRDF (HPP's convention) whose handles and contact surfaces are added to "
                                  "`handles` and `contact_surfaces`; one written here of the same name wins.")
    srdf_handles: list[Name] | None = Field(
        default=None, description="Which of the SRDF's handles to use (default: all), as HPP's handlesPerObject.")
    srdf_contacts: list[Name] | None = Field(
        default=None, description="Which of the SRDF's contacts to use (default: all).")
    shape: Shape | None = None
    mass: float = Field(default=0.1, gt=0, description="Mass (kg) of a shape.")
    inertia: Vec3 | None = Field(
        default=None, description="Principal moments of inertia (kg m^2) of a shape about its frame's axes "
                                  "through its centre (default: a uniform solid of the shape).")
    friction: Friction | None = Field(
        default=None, description="Contact friction (default: lateral 1.0, spinning 0.001, rolling 0 for a shape; "
                                  "the URDF's own for a URDF).")
    handles: list[Handle] = Field(default_factory=list)
    grippers: list[ObjectGripper] = Field(
        default_factory=list, description="Grippers on the object (magnets): other objects' handles they can hold.")
    contact_surfaces: list[ContactSurface] = Field(default_factory=list)
    tags: list[Tag] = Field(default_factory=list)

    @field_validator("inertia")
    @classmethod
    def _physical_inertia(cls, v):
        return _check_principal_moments(v)

    @model_validator(mode="after")
    def _one_geometry(self):
        if (self.urdf is None) == (self.shape is None):
            raise ValueError("give exactly one of `urdf` or `shape`")
        if self.srdf is not None and self.urdf is None:
            raise ValueError("`srdf` describes a URDF object: give `urdf` too (a shape has no SRDF)")
        if self.srdf is None and (self.srdf_handles is not None or self.srdf_contacts is not None):
            raise ValueError("`srdf_handles` and `srdf_contacts` select from an `srdf`: give it")
        if self.urdf is not None and self.inertia is not None:
            raise ValueError("`inertia` is for a shape: a URDF object's inertia comes from its <inertial>")
        return self


# --------------------------------------------------------------------------- environment


class Obstacle(StrictModel):
    """A static body of the environment: a URDF or a primitive shape at ``pose``.

    ``tags`` are fiducials stuck on it, poses in the obstacle frame: a camera that sees one
    measures the environment's pose, so a put/lift onto an environment surface can servo
    on the object's pose relative to that surface (paper IV-B e).
    """

    name: Name
    urdf: str | None = None
    package_dirs: list[str] = Field(
        default_factory=list, description="Where `package://` URIs of its URDF are looked up (relative to the spec).")
    shape: Shape | None = None
    pose: Pose = Field(default_factory=Pose, description="Obstacle frame in the world frame.")
    joints: dict[str, float] = Field(
        default_factory=dict,
        description="A jointed URDF (furniture: drawers, doors): the values its movable joints are held at "
                    "(others: 0, or the middle of limits that exclude 0). Planning sees one rigid body.")
    friction: Friction | None = Field(
        default=None, description="Contact friction of the obstacle and so of the surfaces it carries (default: "
                                  "lateral 1.0, spinning 0.001, rolling 0 for a shape; the URDF's own for a URDF).")
    tags: list[Tag] = Field(default_factory=list, description="Fiducials on the obstacle (poses in the obstacle "
                                                              "frame), for visual servoing of put/lift.")

    @model_validator(mode="after")
    def _one_geometry(self):
        if (self.urdf is None) == (self.shape is None):
            raise ValueError("give exactly one of `urdf` or `shape`")
        return self


class Environment(StrictModel):
    obstacles: list[Obstacle] = Field(default_factory=list)
    contact_surfaces: list[ContactSurface] = Field(
        default_factory=list, description="Polygons in the world frame, normals up."
    )


# --------------------------------------------------------------------------- task


class ObjectPlacement(StrictModel):
    """Where an object is: its pose in the world frame."""

    pose: Pose


class Task(StrictModel):
    """Initial configuration and goal.

    ``initial.robots[robot][joint]`` gives joint values (others take the middle of
    their limits, clipped to 0 when 0 is allowed); ``initial.objects[object]`` the
    object poses. ``goal.objects[object]`` are the placements to reach; ``goal.robots``
    optionally a final robot configuration (with ``goal.base_poses`` for a floating base).
    """

    initial: InitialState
    goal: GoalState


class InitialState(StrictModel):
    robots: dict[str, dict[str, float]] = Field(default_factory=dict)
    objects: dict[str, ObjectPlacement] = Field(default_factory=dict)


class GoalState(StrictModel):
    objects: dict[str, ObjectPlacement] = Field(default_factory=dict)
    robots: dict[str, dict[str, float]] = Field(default_factory=dict)
    base_poses: dict[str, Pose] = Field(
        default_factory=dict,
        description="Final pose of a floating base, by robot (with `robots`: a whole-body goal configuration).")
    position_tolerance: float = Field(default=1e-3, gt=0)
    orientation_tolerance: float = Field(default=1e-2, gt=0)


Task.model_rebuild()


class GraspRule(StrictModel):
    """Which grippers may grasp which handles.

    ``grippers`` and ``handles`` are lists of full regexes (``re.fullmatch``) over
    scoped names. Rules are applied in order; the last that matches a
    (gripper, handle) pair decides. Without any rule, every gripper may grasp
    every handle.
    """

    grippers: list[str] = Field(min_length=1)
    handles: list[str] = Field(min_length=1)
    allow: bool = True


class StateRule(StrictModel):
    """Which whole grasp states the graph has (HPP's ``Rule(grippers, handles, link)``).

    ``grippers`` and ``handles`` are paired lists of full regexes (``re.fullmatch``) over
    scoped names: each gripper takes the handle pattern paired with the first gripper
    pattern that matches it. A rule applies to a grasp state when every gripper it matches
    holds a handle its pattern matches, ``""`` matching a gripper that holds nothing. The
    first rule that applies decides (``allow``, HPP's ``link``); once there are state rules,
    a state none applies to is not built (HPP's default). Grasp rules still decide pairs.
    """

    grippers: list[str] = Field(min_length=1)
    handles: list[str] = Field(min_length=1)
    allow: bool = True

    @model_validator(mode="after")
    def _paired(self):
        if len(self.grippers) != len(self.handles):
            raise ValueError(f"`grippers` has {len(self.grippers)} patterns and `handles` {len(self.handles)}: "
                             "they are paired, give one handle pattern per gripper pattern")
        return self


# --------------------------------------------------------------------------- settings


class TransitionWeight(StrictModel):
    """Weight of the graph transitions a pattern names (HPP's ``setWeight``).

    ``transitions`` are full regexes (``re.fullmatch``) over a transition's name or the name
    of the HPP waypoint edge it belongs to (``"r/g > box/h | f"``); the last rule that matches
    decides. Default weights: 1, loops 0. The planner picks a move with probability
    proportional to its weight; 0 never explores along it.
    """

    transitions: list[str] = Field(min_length=1)
    weight: float = Field(ge=0)


class PlannerSettings(StrictModel):
    seed: int = Field(default=0, ge=0)
    timeout_s: float = Field(default=60.0, gt=0)
    max_iterations: int = Field(default=5000, gt=0)
    error_threshold: float = Field(default=1e-4, gt=0, description="Constraint residual accepted (HPP default).")
    max_projection_iterations: int = Field(default=40, gt=0)
    validation_step: float = Field(default=0.01, gt=0, description="Max config distance between collision checks.")
    extend_step: float = Field(default=1.0, gt=0)
    pruning_tries: int = Field(default=50, gt=0)
    shortcut_iterations: int = Field(default=100, ge=0)
    preplacement_distance: float = Field(default=0.05, gt=0)
    placement_margin: float = Field(default=1e-4, ge=0)
    joint_limit_margin: float = Field(
        default=0.02, ge=0, description="Radians the planner keeps every unlocked revolute joint from its "
        "limits (sampling, projection; less where the initial configuration is nearer): room for the "
        "controller's corrections.")
    transition_weights: list[TransitionWeight] = Field(
        default_factory=list, description="Weights of transitions by name pattern (last match decides).")


class RecoverySettings(StrictModel):
    """Replanning when a run fails recoverably (``taskc run --recover`` turns it on too)."""

    enabled: bool = Field(default=False, description="Replan from the estimated state after a recoverable "
                          "failure (an object dropped, a grasp lost, a segment error beyond its bound).")
    attempts: int = Field(default=3, ge=1, le=20, description="Replans allowed in one run.")
    timeout_s: float = Field(default=10.0, gt=0, description="Planning budget of one replan (s).")


class ControllerSettings(StrictModel):
    rate_hz: float = Field(default=500.0, gt=0)
    templates: str | None = Field(default=None, description="Template directory (default: the built-in ones).")
    visual_servoing: bool = True
    gains: dict[str, float] = Field(default_factory=dict, description="Per task type gain overrides.")
    recovery: RecoverySettings = Field(default_factory=RecoverySettings)


class Spec(StrictModel):
    """A whole taskc spec file."""

    version: Literal[1] = Field(default=SPEC_VERSION, description="Spec format version.")
    name: Name
    description: str = ""
    robots: list[Robot] = Field(min_length=1)
    objects: list[Object] = Field(default_factory=list)
    environment: Environment = Field(default_factory=Environment)
    task: Task
    grasp_rules: list[GraspRule] = Field(default_factory=list)
    state_rules: list[StateRule] = Field(
        default_factory=list, description="Which whole grasp states the graph has (first applying rule decides).")
    planner: PlannerSettings = Field(default_factory=PlannerSettings)
    controller: ControllerSettings = Field(default_factory=ControllerSettings)
