"""The PyBullet bodies of a spec's scene (robots, objects, obstacles) and where world frames sit.

Every body is loaded from what the world model was built from (same URDFs, same
shapes, same poses), so a configuration means the same thing in both:

* a robot's URDF is loaded fixed at its ``base_pose``; its ``package://`` and relative
  mesh references are rewritten to the absolute files the world model found
  (:func:`taskc.spec.resolve.resolve_urdf_mesh`), so PyBullet needs no search path;
* an object is its URDF, or its primitive shape (exact size: the world model's
  collision shape is smaller by ``CONTACT_TOLERANCE``, a planning margin, not physics),
  with the spec's mass, principal inertia and friction;
* an obstacle is static (mass 0) at its pose.

Frames. PyBullet reports a body's *base* at its inertial frame; the world model's
object and robot frames are the URDF root link. With ``T_link_com`` the root link's
local inertial frame, ``T_world_link = T_world_com · T_link_com⁻¹``. A non-root link's
frame is PyBullet's ``worldLinkFrame`` (the URDF link frame). A world-model frame
(gripper, camera, tag, handle) is anchored on the body frame it descends from:
``T_world_frame = T_world_link · T_link_frame`` (:class:`FrameAnchor`).
"""

from __future__ import annotations

import re
import tempfile
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import pybullet

from taskc.errors import TaskcError
from taskc.spec.models import Friction, Object, Obstacle, Shape
from taskc.spec.resolve import mesh_package_dirs, resolve_path, resolve_urdf_mesh
from taskc.world import World
from taskc.world.build import OBJECT_COLOR, OBSTACLE_COLOR, se3_from_pose

#: The one link of a primitive shape's body, as the world model names it (``<name>/base_link``).
SHAPE_LINK = "base_link"

#: Friction of a shape object or obstacle without a ``friction`` key (the documented default).
DEFAULT_FRICTION = Friction()


class SimulationError(TaskcError):
    """The simulation cannot be built from the spec, or was used wrongly (the message says how)."""


def se3_from_bullet(position, orientation) -> pin.SE3:
    """The SE(3) element of a PyBullet position and quaternion ``[x, y, z, w]``."""
    return pin.XYZQUATToSE3(np.concatenate([position, orientation]))


def bullet_from_se3(pose: pin.SE3) -> tuple[list[float], list[float]]:
    """PyBullet position and quaternion ``[x, y, z, w]`` of an SE(3) element."""
    xyzquat = pin.SE3ToXYZQUAT(pose)
    return xyzquat[:3].tolist(), xyzquat[3:].tolist()


@dataclass(frozen=True)
class FrameAnchor:
    """Where a world-model frame sits in PyBullet: ``T_world_frame = T_world_link · T_link_frame``.

    ``T_world_link`` is the pose of link ``link`` of ``body``; ``body`` is ``None`` for a frame
    fixed in the world (``T_link_frame`` is then ``T_world_frame``);
    ``link`` is ``-1`` for a body's root link.
    """

    body: int | None
    link: int
    T_link_frame: pin.SE3


@dataclass(frozen=True)
class LoadedBody:
    """One PyBullet body: its id, its root link's ``T_link_com``, its link indices by URDF name."""

    body: int
    T_link_com: pin.SE3
    links: dict[str, int]  # URDF link name -> PyBullet link index (-1: root)


def inertial_offset(client: int, body: int) -> pin.SE3:
    """``T_link_com``: the root link's inertial frame in its link frame."""
    info = pybullet.getDynamicsInfo(body, -1, physicsClientId=client)
    return se3_from_bullet(info[3], info[4])


def link_indices(client: int, body: int) -> dict[str, int]:
    """URDF link name -> PyBullet link index, the root link as ``-1``."""
    links = {pybullet.getBodyInfo(body, physicsClientId=client)[0].decode(): -1}
    for index in range(pybullet.getNumJoints(body, physicsClientId=client)):
        links[pybullet.getJointInfo(body, index, physicsClientId=client)[12].decode()] = index
    return links


_MESH_FILENAME = re.compile(r'(<mesh\b[^>]*\bfilename\s*=\s*)(["\'])(.*?)\2')


def urdf_with_absolute_meshes(urdf_path: Path, base_dir: Path, package_dirs: list[str]) -> str:
    """The URDF text, every mesh file it names replaced by the absolute path the world model uses.

    A mesh that cannot be found is left as written (``taskc validate`` reports it).
    """
    dirs = mesh_package_dirs(urdf_path, base_dir, package_dirs)

    def absolute(match: re.Match) -> str:
        found = resolve_urdf_mesh(match.group(3), urdf_path, dirs)
        return f"{match.group(1)}{match.group(2)}{found or match.group(3)}{match.group(2)}"

    return _MESH_FILENAME.sub(absolute, urdf_path.read_text())


def load_urdf(
    client: int, urdf_path: Path, base_dir: Path, package_dirs: list[str], fixed: bool
) -> int:
    """Load a URDF (inertia from the file, meshes resolved as the world model resolves them)."""
    text = urdf_with_absolute_meshes(urdf_path, base_dir, package_dirs)
    with tempfile.TemporaryDirectory(prefix="taskc-urdf-") as directory:
        rewritten = Path(directory) / urdf_path.name
        rewritten.write_text(text)
        try:
            return pybullet.loadURDF(
                str(rewritten),
                useFixedBase=fixed,
                flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
                physicsClientId=client,
            )
        except pybullet.error as error:
            raise SimulationError(f"PyBullet could not load {urdf_path}: {error}") from None


#: The broadphase filter PyBullet's URDF loader gives a moving link without ``group``/``mask``
#: attributes on its ``<collision>`` (Bullet's ``DefaultFilter`` and ``AllFilter``).
DEFAULT_COLLISION_FILTER = (1, -1)


def collision_filters(urdf_path: Path) -> dict[str, tuple[int, int]]:
    """``(group, mask)`` of every link's collision in PyBullet, by link name: as the URDF sets them
    (Bullet reads the ``group`` and ``mask`` attributes of ``<collision>``), or the loader's default
    for a moving link (:data:`DEFAULT_COLLISION_FILTER`)."""
    filters = {}
    for element in ElementTree.parse(urdf_path).getroot().iter("link"):
        group, mask = DEFAULT_COLLISION_FILTER
        for collision in element.iter("collision"):
            group = int(collision.get("group", group))
            mask = int(collision.get("mask", mask))
        filters[element.get("name")] = (group, mask)
    return filters


def principal_inertia(shape: Shape, mass: float) -> list[float] | None:
    """Principal moments (kg m²) of a uniform solid ``shape`` on its frame's axes (None: mesh)."""
    if shape.type == "box":
        x, y, z = shape.size
        return [
            mass * (y * y + z * z) / 12,
            mass * (x * x + z * z) / 12,
            mass * (x * x + y * y) / 12,
        ]
    if shape.type == "cylinder":
        radial = mass * (3 * shape.radius**2 + shape.length**2) / 12
        return [radial, radial, mass * shape.radius**2 / 2]
    if shape.type == "sphere":
        return [0.4 * mass * shape.radius**2] * 3
    return None


def _shape_arguments(shape: Shape, base_dir: Path) -> tuple[dict, dict]:
    """Keyword arguments of ``createCollisionShape`` and ``createVisualShape`` for a spec shape."""
    if shape.type == "box":
        half = [s / 2 for s in shape.size]
        return (
            {"shapeType": pybullet.GEOM_BOX, "halfExtents": half},
            {"shapeType": pybullet.GEOM_BOX, "halfExtents": half},
        )
    if shape.type == "cylinder":
        return (
            {"shapeType": pybullet.GEOM_CYLINDER, "radius": shape.radius, "height": shape.length},
            {"shapeType": pybullet.GEOM_CYLINDER, "radius": shape.radius, "length": shape.length},
        )
    if shape.type == "sphere":
        return (
            {"shapeType": pybullet.GEOM_SPHERE, "radius": shape.radius},
            {"shapeType": pybullet.GEOM_SPHERE, "radius": shape.radius},
        )
    path = resolve_path(shape.file, base_dir, what="mesh")
    if path.suffix.lower() not in (".obj", ".stl"):
        raise SimulationError(
            f"mesh {path}: PyBullet simulates OBJ and STL meshes only; convert it to one"
        )
    mesh = {"shapeType": pybullet.GEOM_MESH, "fileName": str(path), "meshScale": list(shape.scale)}
    return mesh, dict(mesh)


def create_shape_body(client: int, shape: Shape, base_dir: Path, mass: float, color) -> int:
    """A one-link body of ``shape`` centred on its frame (``mass`` 0: static)."""
    collision_args, visual_args = _shape_arguments(shape, base_dir)
    collision = pybullet.createCollisionShape(**collision_args, physicsClientId=client)
    visual = pybullet.createVisualShape(
        **visual_args, rgbaColor=list(color), physicsClientId=client
    )
    return pybullet.createMultiBody(
        baseMass=mass,
        baseCollisionShapeIndex=collision,
        baseVisualShapeIndex=visual,
        physicsClientId=client,
    )


def set_friction(client: int, body: int, friction: Friction) -> None:
    """Apply ``friction`` to every link of ``body``."""
    for link in range(-1, pybullet.getNumJoints(body, physicsClientId=client)):
        pybullet.changeDynamics(
            body,
            link,
            lateralFriction=friction.lateral,
            spinningFriction=friction.spinning,
            rollingFriction=friction.rolling,
            physicsClientId=client,
        )


def body_friction(client: int, body: int) -> Friction:
    """The friction of ``body``'s root link as PyBullet holds it."""
    info = pybullet.getDynamicsInfo(body, -1, physicsClientId=client)
    return Friction(lateral=info[1], rolling=info[6], spinning=info[7])


def load_object(client: int, obj: Object, base_dir: Path) -> LoadedBody:
    """A movable object: its URDF, or its shape with the spec's mass, inertia and friction."""
    if obj.urdf is not None:
        body = load_urdf(
            client, resolve_path(obj.urdf, base_dir, what="URDF"), base_dir, [], fixed=False
        )
        if obj.friction is not None:
            set_friction(client, body, obj.friction)
    else:
        body = create_shape_body(client, obj.shape, base_dir, obj.mass, OBJECT_COLOR)
        inertia = obj.inertia or principal_inertia(obj.shape, obj.mass)
        if inertia is not None:
            pybullet.changeDynamics(body, -1, localInertiaDiagonal=inertia, physicsClientId=client)
        set_friction(client, body, obj.friction or DEFAULT_FRICTION)
        return LoadedBody(body, pin.SE3.Identity(), {SHAPE_LINK: -1})
    return LoadedBody(body, inertial_offset(client, body), link_indices(client, body))


def load_obstacle(client: int, obstacle: Obstacle, base_dir: Path) -> LoadedBody:
    """A static obstacle at its pose in the world frame."""
    if obstacle.urdf is None:
        body = create_shape_body(client, obstacle.shape, base_dir, 0.0, OBSTACLE_COLOR)
        set_friction(client, body, obstacle.friction or DEFAULT_FRICTION)
        loaded = LoadedBody(body, pin.SE3.Identity(), {SHAPE_LINK: -1})
    else:
        body = load_urdf(
            client, resolve_path(obstacle.urdf, base_dir, what="URDF"), base_dir, [], fixed=True
        )
        if obstacle.friction is not None:
            set_friction(client, body, obstacle.friction)
        loaded = LoadedBody(body, inertial_offset(client, body), link_indices(client, body))
    place_root(client, loaded, se3_from_pose(obstacle.pose))
    return loaded


def place_root(client: int, loaded: LoadedBody, T_world_link: pin.SE3) -> None:
    """Put ``loaded``'s root link frame at ``T_world_link`` (velocities zeroed)."""
    position, orientation = bullet_from_se3(T_world_link * loaded.T_link_com)
    pybullet.resetBasePositionAndOrientation(
        loaded.body, position, orientation, physicsClientId=client
    )
    pybullet.resetBaseVelocity(loaded.body, [0, 0, 0], [0, 0, 0], physicsClientId=client)


def root_pose(client: int, loaded: LoadedBody) -> pin.SE3:
    """``T_world_link`` of ``loaded``'s root link."""
    position, orientation = pybullet.getBasePositionAndOrientation(
        loaded.body, physicsClientId=client
    )
    return se3_from_bullet(position, orientation) * loaded.T_link_com.inverse()


def frame_anchors(world: World, bodies: dict[str, LoadedBody]) -> dict[str, FrameAnchor]:
    """Anchor of every frame of the world model, by name.

    ``bodies`` maps the scope of a name (``<robot>``, ``<object>``, ``env/<obstacle>``) to its
    body. Frames with one parent joint move rigidly together, so a frame is anchored on a
    BODY frame (a URDF link) of its own joint: the one it descends from when there is one,
    else any. Frames of the universe joint with no body (environment surfaces) are fixed in
    the world.
    """
    model = world.model

    def body_link(frame: pin.Frame) -> tuple[int, int] | None:
        scope, _, link = frame.name.rpartition("/")
        loaded = bodies.get(scope)
        if frame.type != pin.FrameType.BODY or loaded is None or link not in loaded.links:
            return None
        return loaded.body, loaded.links[link]

    bodies_on_joint: dict[int, pin.Frame] = {}
    for frame in model.frames:
        if body_link(frame) is not None:
            bodies_on_joint.setdefault(frame.parentJoint, frame)
    anchors = {}
    for frame in model.frames:
        ancestor = frame
        while (
            body_link(ancestor) is None
            and ancestor.name != "universe"
            and model.frames[ancestor.parentFrame].parentJoint == frame.parentJoint
        ):
            ancestor = model.frames[ancestor.parentFrame]
        if body_link(ancestor) is None:
            if frame.parentJoint == 0:
                anchors[frame.name] = FrameAnchor(None, -1, pin.SE3(frame.placement))
                continue
            ancestor = bodies_on_joint.get(frame.parentJoint)
            if ancestor is None:
                continue
        body, link = body_link(ancestor)
        anchors[frame.name] = FrameAnchor(
            body, link, ancestor.placement.inverse() * frame.placement
        )
    return anchors
