"""Assemble one Pinocchio model (and its coal geometry) from a spec.

The world model is the kinematic tree of every robot at its base pose, plus one
free-flyer joint per object, plus the static obstacles hanging off the universe
joint. Names are scoped so that two identical robots can coexist:

* robot joints, links and geometries: ``"<robot>/<urdf name>"``; a floating-base
  robot's free-flyer root ``"<robot>/root_joint"`` (its ``base_pose`` is the initial value), a
  mobile-base robot's planar root ``"<robot>/root_joint"`` (x, y, yaw of ``base_pose``);
* object joint ``"<object>/root_joint"``, body frame ``"<object>/base_link"``;
* gripper frames ``"<robot>/<gripper>"``, handle frames ``"<object>/<handle>"``,
  surface frames ``"<object>/<surface>"`` or ``"env/<surface>"``, tag frames
  ``"<object>/tag<id>"``, ``"<robot>/<gripper>/tag<id>"`` and ``"env/<obstacle>/tag<id>"``, camera
  frames ``"<robot>/<camera>"``;
* obstacles ``"env/<obstacle>"``.

An obstacle's tag frame hangs off the universe at its world pose
``T_world_tag = T_world_obstacle T_obstacle_tag`` (the spec gives the tag in the obstacle frame).

Contact surface frames sit at the polygon centroid with their z axis along the
polygon normal (right-hand rule of the vertex order).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from taskc.errors import ResolveError, WorldError
from taskc.spec.models import Object, Obstacle, Pose, Shape, Spec
from taskc.spec.resolve import mesh_package_dirs, resolve_path


def se3_from_pose(pose: Pose) -> pin.SE3:
    """The SE(3) element of a spec pose (quaternion x, y, z, w)."""
    x, y, z, w = pose.quaternion()
    return pin.SE3(pin.Quaternion(w, x, y, z).toRotationMatrix(), np.array(pose.position, dtype=float))


@dataclass(frozen=True)
class SurfaceGeometry:
    """A convex planar contact polygon expressed in its own frame.

    ``vertices_2d`` (N x 2) are the polygon corners in the surface frame's x-y
    plane, counter-clockwise seen from +z; the frame origin is the centroid and
    +z the outward normal. ``owner`` is the object name, or ``None`` for the environment.
    """

    name: str
    owner: str | None
    frame_id: int
    vertices_2d: np.ndarray


@dataclass
class Ownership:
    """Who each geometry object belongs to: ``("robot", name)``, ``("object", name)`` or ``("env", name)``."""

    kind: str
    name: str


def surface_frame(polygon: list[list[float]]) -> tuple[pin.SE3, np.ndarray]:
    """Frame at the polygon centroid, z along its normal; returns (placement in parent, N x 2 vertices)."""
    points = np.asarray(polygon, dtype=float)
    centre = points.mean(axis=0)
    normal = np.zeros(3)
    for i in range(len(points)):  # Newell's method: robust normal of a planar polygon
        a, b = points[i], points[(i + 1) % len(points)]
        normal += np.cross(a - centre, b - centre)
    if np.linalg.norm(normal) < 1e-12:
        raise WorldError("degenerate contact polygon (zero area)")
    z_axis = normal / np.linalg.norm(normal)
    x_axis = points[0] - centre
    x_axis -= z_axis * x_axis.dot(z_axis)
    x_axis /= np.linalg.norm(x_axis)
    rotation = np.column_stack([x_axis, np.cross(z_axis, x_axis), z_axis])
    placement = pin.SE3(rotation, centre)
    local = (points - centre) @ rotation
    return placement, local[:, :2].copy()


#: Penetration (m) tolerated between an object and anything else: a primitive
#: object's collision shape is this much smaller on every side than its visual.
CONTACT_TOLERANCE = 1e-3


def coal_geometry(shape: Shape, base_dir: Path, shrink: float = 0.0) -> coal.CollisionGeometry:
    """The coal geometry of a primitive or mesh shape (centred on its frame).

    ``shrink`` (m) is removed from every side of a primitive; meshes are kept as they are.
    """
    if shape.type == "box":
        return coal.Box(*[max(s - 2 * shrink, 1e-6) for s in shape.size])
    if shape.type == "cylinder":
        return coal.Cylinder(max(shape.radius - shrink, 1e-6), max(shape.length - 2 * shrink, 1e-6))
    if shape.type == "sphere":
        return coal.Sphere(max(shape.radius - shrink, 1e-6))
    path = resolve_path(shape.file, base_dir, what="mesh")
    loader = coal.MeshLoader()
    return loader.load(str(path), np.asarray(shape.scale, dtype=float))


def _prefix_names(model: pin.Model, geoms: list[pin.GeometryModel], prefix: str) -> None:
    for i in range(1, model.njoints):
        model.names[i] = prefix + model.names[i]
    for i in range(len(model.frames)):
        if model.frames[i].name != "universe":
            model.frames[i].name = prefix + model.frames[i].name
    for geom in geoms:
        for obj in geom.geometryObjects:
            obj.name = prefix + obj.name


def _load_urdf(urdf: str, base_dir: Path, package_dirs: list[str], root_joint=None):
    """Model, collision and visual geometry of a URDF (meshes resolved through package dirs)."""
    path = resolve_path(urdf, base_dir, package_dirs, what="URDF")
    dirs = mesh_package_dirs(path, base_dir, package_dirs)
    try:
        if root_joint is None:
            model = pin.buildModelFromUrdf(str(path))
        else:
            model = pin.buildModelFromUrdf(str(path), root_joint)
        collision = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.COLLISION, package_dirs=dirs)
        visual = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.VISUAL, package_dirs=dirs)
    except (ValueError, RuntimeError, OSError) as error:
        raise ResolveError(f"could not load URDF {path}: {error}; mesh search dirs: {', '.join(dirs)}") from None
    return path, model, collision, visual


def _set_joint_limits(model: pin.Model, limits: dict[str, list[float]]) -> None:
    """Replace the URDF position limits of the joints ``robots[].joint_limits`` names (validated)."""
    for joint, (lower, upper) in limits.items():
        q_index = model.idx_qs[model.getJointId(joint)]
        model.lowerPositionLimit[q_index] = lower
        model.upperPositionLimit[q_index] = upper


def _held_fixed(model: pin.Model, collision, visual, values: dict[str, float]):
    """A jointed obstacle as one rigid body: every joint locked at ``obstacles[].joints`` (validated).

    A joint not given is held at 0, or at the middle of its limits when they exclude 0 (as a
    robot's initial joints); a continuous joint's angle ``a`` is ``q = (cos a, sin a)``.
    Pinocchio's reduced model keeps each geometry at its place for that configuration.
    """
    q = pin.neutral(model)
    for joint in range(1, model.njoints):
        index, width = model.idx_qs[joint], model.nqs[joint]
        value = values.get(model.names[joint])
        lower, upper = model.lowerPositionLimit[index], model.upperPositionLimit[index]
        if width == 2:  # continuous: unit complex number
            angle = 0.0 if value is None else value
            q[index:index + 2] = [np.cos(angle), np.sin(angle)]
        elif width == 1:
            q[index] = value if value is not None else (0.0 if lower <= 0.0 <= upper else (lower + upper) / 2)
    reduced, (collision, visual) = pin.buildReducedModel(model, [collision, visual], list(range(1, model.njoints)), q)
    return reduced, collision, visual


def _root_placement(robot) -> pin.SE3:
    """Where a robot's root hangs off the universe: its base pose (fixed base), the identity (floating
    base), the height of its base pose (planar base: x, y, yaw are the joint's)."""
    if robot.base == "fixed":
        return se3_from_pose(robot.base_pose)
    if robot.base == "planar":
        return pin.SE3(np.eye(3), np.array([0.0, 0.0, robot.base_pose.position[2]]))
    return pin.SE3.Identity()


#: Display colours (RGBA) of primitive objects and obstacles.
OBJECT_COLOR = np.array([0.95, 0.55, 0.15, 1.0])
OBSTACLE_COLOR = np.array([0.6, 0.45, 0.3, 1.0])


def _primitive_body(name: str, shape: Shape, mass: float, base_dir: Path, free_flyer: bool):
    """A one-body Pinocchio model carrying ``shape`` (free-flyer joint when ``free_flyer``)."""
    model = pin.Model()
    if free_flyer:
        joint = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root_joint")
        model.appendBodyToJoint(joint, _inertia(shape, mass), pin.SE3.Identity())
        joint_frame = model.addJointFrame(joint, 0)
        body_frame = model.addBodyFrame("base_link", joint, pin.SE3.Identity(), joint_frame)
    else:
        joint = 0
        body_frame = model.addFrame(pin.Frame("base_link", 0, 0, pin.SE3.Identity(), pin.FrameType.BODY))
    shrink = CONTACT_TOLERANCE if free_flyer else 0.0
    collision = pin.GeometryModel()
    collision.addGeometryObject(pin.GeometryObject("base_link_0", joint, body_frame, pin.SE3.Identity(),
                                                   coal_geometry(shape, base_dir, shrink)))
    visual = pin.GeometryModel()
    visual.addGeometryObject(pin.GeometryObject("base_link_0", joint, body_frame, pin.SE3.Identity(),
                                                coal_geometry(shape, base_dir)))
    for geometry_model in (collision, visual):
        geometry_model.geometryObjects[0].meshColor = OBJECT_COLOR if free_flyer else OBSTACLE_COLOR
    return model, collision, visual


def _inertia(shape: Shape, mass: float) -> pin.Inertia:
    if shape.type == "box":
        return pin.Inertia.FromBox(mass, *shape.size)
    if shape.type == "cylinder":
        return pin.Inertia.FromCylinder(mass, shape.radius, shape.length)
    if shape.type == "sphere":
        return pin.Inertia.FromSphere(mass, shape.radius)
    return pin.Inertia.FromSphere(mass, 0.05)


@dataclass
class AssembledModel:
    model: pin.Model
    collision: pin.GeometryModel
    visual: pin.GeometryModel
    ownership: dict[str, Ownership]  # geometry name -> owner
    urdf_paths: dict[str, Path]  # robot name -> resolved URDF
    surfaces: dict[str, SurfaceGeometry]


class _Assembler:
    def __init__(self, spec: Spec, base_dir: Path):
        self.spec = spec
        self.base_dir = base_dir
        self.model = pin.Model()
        self.model.name = spec.name
        self.collision = pin.GeometryModel()
        self.visual = pin.GeometryModel()
        self.ownership: dict[str, Ownership] = {}
        self.urdf_paths: dict[str, Path] = {}
        self.surfaces: dict[str, SurfaceGeometry] = {}

    def append(self, model, collision, visual, placement: pin.SE3, owner: Ownership, prefix: str):
        _prefix_names(model, [collision, visual], prefix)
        for obj in collision.geometryObjects:
            self.ownership[obj.name] = owner
        combined, self.collision = pin.appendModel(self.model, model, self.collision, collision, 0, placement)
        _, self.visual = pin.appendModel(self.model, model, self.visual, visual, 0, placement)
        self.model = combined

    def add_robots(self):
        """Each robot at its base pose; a floating-base robot on a free-flyer ``"<robot>/root_joint"``
        hung off the universe at the identity (its ``base_pose`` is then the free-flyer's initial value), a
        mobile-base robot on a planar ``"<robot>/root_joint"`` at height ``base_pose.z`` (x, y and yaw are
        its initial value)."""
        for robot in self.spec.robots:
            root = {"floating": pin.JointModelFreeFlyer, "planar": pin.JointModelPlanar}.get(robot.base)
            path, model, collision, visual = _load_urdf(robot.urdf, self.base_dir, robot.package_dirs,
                                                        root and root())
            _set_joint_limits(model, robot.joint_limits)
            self.urdf_paths[robot.name] = path
            self.append(model, collision, visual, _root_placement(robot), Ownership("robot", robot.name),
                        f"{robot.name}/")

    def add_objects(self):
        for obj in self.spec.objects:
            model, collision, visual = self._object_model(obj)
            self.append(model, collision, visual, pin.SE3.Identity(), Ownership("object", obj.name), f"{obj.name}/")

    def _object_model(self, obj: Object):
        if obj.shape is not None:
            return _primitive_body(obj.name, obj.shape, obj.mass, self.base_dir, free_flyer=True)
        _, model, collision, visual = _load_urdf(obj.urdf, self.base_dir, obj.package_dirs,
                                                 root_joint=pin.JointModelFreeFlyer())
        return model, collision, visual

    def add_obstacles(self):
        for obstacle in self.spec.environment.obstacles:
            model, collision, visual = self._obstacle_model(obstacle)
            self.append(model, collision, visual, se3_from_pose(obstacle.pose),
                        Ownership("env", obstacle.name), f"env/{obstacle.name}/")

    def _obstacle_model(self, obstacle: Obstacle):
        if obstacle.shape is not None:
            return _primitive_body(obstacle.name, obstacle.shape, 1.0, self.base_dir, free_flyer=False)
        _, model, collision, visual = _load_urdf(obstacle.urdf, self.base_dir, obstacle.package_dirs)
        if model.njoints > 1:
            return _held_fixed(model, collision, visual, obstacle.joints)
        return model, collision, visual

    def frame_id(self, name: str, what: str) -> int:
        if not self.model.existFrame(name):
            raise WorldError(f"{what}: frame `{name}` does not exist in the world model")
        return self.model.getFrameId(name)

    def add_frame(self, name: str, parent_frame_name: str, placement: pin.SE3) -> int:
        parent = self.model.frames[self.frame_id(parent_frame_name, name)]
        frame = pin.Frame(name, parent.parentJoint, self.frame_id(parent_frame_name, name),
                          parent.placement * placement, pin.FrameType.OP_FRAME)
        return self.model.addFrame(frame)

    def add_task_frames(self):
        for robot in self.spec.robots:
            for gripper in robot.grippers:
                name = f"{robot.name}/{gripper.name}"
                self.add_frame(name, f"{robot.name}/{gripper.link}", se3_from_pose(gripper.pose))
                for tag in gripper.tags:
                    self.add_frame(f"{name}/tag{tag.id}", name, se3_from_pose(tag.pose))
            if robot.camera is not None:
                self.add_frame(f"{robot.name}/{robot.camera.name}", f"{robot.name}/{robot.camera.link}",
                               se3_from_pose(robot.camera.pose))
        for obj in self.spec.objects:
            body = f"{obj.name}/base_link"
            for handle in obj.handles:
                self.add_frame(f"{obj.name}/{handle.name}", body, se3_from_pose(handle.pose))
            for gripper in obj.grippers:
                self.add_frame(f"{obj.name}/{gripper.name}", body, se3_from_pose(gripper.pose))
            for tag in obj.tags:
                self.add_frame(f"{obj.name}/tag{tag.id}", body, se3_from_pose(tag.pose))
            for surface in obj.contact_surfaces:
                self._add_surface(f"{obj.name}/{surface.name}", obj.name, body, surface.polygon)
        for surface in self.spec.environment.contact_surfaces:
            self._add_surface(f"env/{surface.name}", None, "universe", surface.polygon)
        for obstacle in self.spec.environment.obstacles:
            T_world_obstacle = se3_from_pose(obstacle.pose)
            for tag in obstacle.tags:
                self.add_frame(f"env/{obstacle.name}/tag{tag.id}", "universe",
                               T_world_obstacle * se3_from_pose(tag.pose))

    def _add_surface(self, name: str, owner: str | None, parent: str, polygon):
        placement, vertices = surface_frame(polygon)
        if _signed_area(vertices) < 0:
            vertices = vertices[::-1].copy()
        frame_id = self.add_frame(name, parent, placement)
        self.surfaces[name] = SurfaceGeometry(name, owner, frame_id, vertices)

    def result(self) -> AssembledModel:
        return AssembledModel(self.model, self.collision, self.visual, self.ownership, self.urdf_paths, self.surfaces)


def _signed_area(vertices: np.ndarray) -> float:
    x, y = vertices[:, 0], vertices[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def assemble(spec: Spec, base_dir: Path) -> AssembledModel:
    """Build the world's Pinocchio model, collision and visual geometry from ``spec``."""
    assembler = _Assembler(spec, base_dir)
    assembler.add_robots()
    assembler.add_objects()
    assembler.add_obstacles()
    assembler.add_task_frames()
    return assembler.result()
