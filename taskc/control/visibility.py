"""Predicted visibility of visual features along a planned segment (paper IV-B h).

A visual-servoing task is inserted only where the tags it needs are predicted
visible from the robot's camera. At a configuration ``q`` a tag is visible when

1. its face is turned towards the camera (tag z axis, out of the face, against the line of sight);
2. its four corners are in the camera frustum: depth in ``[near, far]`` and
   pixel within the image (pinhole model of the spec's intrinsics, OpenCV frame:
   z forward, x right, y down);
3. its edge in the image is at least ``min_tag_pixels`` long (detection drops below ~15 px);
4. no collision geometry cuts a line of sight: a thin coal capsule from the camera
   centre to each corner (stopping 2 mm short of the tag) is tested against every
   collision geometry except the bodies carrying the tag. The camera's own link is an
   occluder like any other: a camera is mounted outside its link's geometry (the renderer
   draws that link too, so a tag behind it is not seen).

Frame poses come from the :class:`~taskc.world.World` at the plan's configurations.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin

from taskc.world import World

#: Radius of the line-of-sight capsule (m) and the margin left before the tag (m).
RAY_RADIUS = 1e-4
RAY_END_MARGIN = 2e-3


@dataclass(frozen=True)
class CameraInfo:
    robot: str
    name: str  # "<robot>/<camera>"
    frame_id: int
    link_frame: str  # "<robot>/<link>"
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    near: float
    far: float


@dataclass(frozen=True)
class TagInfo:
    """A tag and what carries it: an object (``"<object>"``), a gripper (``"<robot>/<gripper>"``)
    or an obstacle of the environment (``"env/<obstacle>"``)."""

    carrier: str
    tag_id: int
    name: str  # "<object>/tag<id>", "<robot>/<gripper>/tag<id>" or "env/<obstacle>/tag<id>"
    frame_id: int
    size: float
    carrier_geometries: tuple[int, ...] = ()  # bodies the tag is stuck on: never occluders of it


@dataclass
class TagView:
    """Whether one tag is visible at one configuration, and why not."""

    visible: bool
    reason: str
    pixels: float = 0.0


@dataclass
class VisibilityReport:
    """Visibility of a set of needed tags along a segment's samples."""

    visible_fraction: float
    samples: int
    first_failure_t: float | None = None
    first_failure: str | None = None
    min_pixels: float | None = None
    per_sample: list[bool] = field(default_factory=list)
    seen: list[str] = field(default_factory=list)  # tags found visible at some sample

    def to_dict(self) -> dict:
        return {"visible_fraction": round(self.visible_fraction, 4), "samples": self.samples,
                "first_failure_t": self.first_failure_t, "first_failure": self.first_failure,
                "min_tag_pixels": None if self.min_pixels is None else round(self.min_pixels, 1),
                "seen_tags": self.seen}


def cameras(world: World) -> dict[str, CameraInfo]:
    """The camera of every robot that has one, by robot name."""
    result = {}
    for robot in world.spec.robots:
        camera = robot.camera
        if camera is None:
            continue
        name = f"{robot.name}/{camera.name}"
        k = camera.intrinsics
        result[robot.name] = CameraInfo(robot.name, name, world.model.getFrameId(name),
                                        f"{robot.name}/{camera.link}", k.width, k.height, k.fx, k.fy,
                                        k.cx, k.cy, camera.near, camera.far)
    return result


#: Key of :func:`tags` under which every tag of the environment's obstacles is listed.
ENVIRONMENT = "env"


def tags(world: World) -> dict[str, list[TagInfo]]:
    """The tags of every object (by object name), gripper (by ``"<robot>/<gripper>"``) and of the
    environment (under :data:`ENVIRONMENT`, all obstacles together); none: empty list.

    The environment is one static rigid body in the world model, so any of its tags measures
    the pose of every environment surface (``env/<surface>``): the obstacles' tags are listed
    together. Each tag's carrier geometries (never occluders of it) are those of its obstacle.
    """
    result = {}
    for obj in world.spec.objects:
        geometries = world.objects[obj.name].geometries
        result[obj.name] = [TagInfo(obj.name, t.id, f"{obj.name}/tag{t.id}",
                                    world.model.getFrameId(f"{obj.name}/tag{t.id}"), t.size, geometries)
                            for t in obj.tags]
    for robot in world.spec.robots:
        for gripper in robot.grippers:
            name = f"{robot.name}/{gripper.name}"
            geometries = world.grippers[name].body_geometries
            result[name] = [TagInfo(name, t.id, f"{name}/tag{t.id}", world.model.getFrameId(f"{name}/tag{t.id}"),
                                    t.size, geometries) for t in gripper.tags]
    result[ENVIRONMENT] = []
    for obstacle in world.spec.environment.obstacles:
        carrier = f"env/{obstacle.name}"
        geometries = tuple(i for i, g in enumerate(world.collision_model.geometryObjects)
                           if g.name.startswith(carrier + "/"))
        for tag in obstacle.tags:
            name = f"{carrier}/tag{tag.id}"
            result[ENVIRONMENT].append(TagInfo(carrier, tag.id, name, world.model.getFrameId(name),
                                               tag.size, geometries))
    return result


class VisibilityChecker:
    """Frustum, facing, size and occlusion tests of tags against the world's collision geometry."""

    def __init__(self, world: World, min_tag_pixels: float = 15.0):
        self.world = world
        self.min_tag_pixels = min_tag_pixels
        self.geometries = world.collision_model.geometryObjects
        self.request = coal.CollisionRequest()
        # Bounding spheres (centre in the geometry frame, radius) for a vectorized broad phase.
        centres, radii = [], []
        for obj in self.geometries:
            geometry = obj.geometry
            geometry.computeLocalAABB()
            centres.append(np.array(geometry.aabb_center, dtype=float))
            radii.append(float(geometry.aabb_radius))
        self._centres = np.array(centres).reshape(-1, 3)
        self._radii = np.array(radii)


    def view(self, q: np.ndarray, camera: CameraInfo, tag: TagInfo, *, update: bool = True) -> TagView:
        """Whether ``tag`` is seen by ``camera`` at ``q`` (geometry placements updated unless ``update`` is False)."""
        world = self.world
        if update:
            world.update_geometry(q)  # also runs forward kinematics of joints
            pin.updateFramePlacements(world.model, world.data)
        T_world_camera = world.data.oMf[camera.frame_id]
        T_world_tag = world.data.oMf[tag.frame_id]
        T_camera_tag = T_world_camera.actInv(T_world_tag)
        half = tag.size / 2
        corners_tag = np.array([[-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0]])
        corners = corners_tag @ T_camera_tag.rotation.T + T_camera_tag.translation  # in camera frame
        # 1. facing: the tag's normal must point back towards the camera.
        normal = T_camera_tag.rotation[:, 2]
        if normal.dot(-T_camera_tag.translation) <= 0:
            return TagView(False, f"{tag.name} faces away from {camera.name}")
        # 2. frustum.
        depth = corners[:, 2]
        if depth.min() < camera.near:
            return TagView(False, f"{tag.name} is out of the frustum of {camera.name} "
                                  f"(closer than near = {camera.near:g} m: {depth.min():.3f} m)")
        if depth.max() > camera.far:
            return TagView(False, f"{tag.name} is out of the frustum of {camera.name} "
                                  f"(farther than far = {camera.far:g} m: {depth.max():.3f} m)")
        u = camera.fx * corners[:, 0] / depth + camera.cx
        v = camera.fy * corners[:, 1] / depth + camera.cy
        if u.min() < 0 or v.min() < 0 or u.max() > camera.width or v.max() > camera.height:
            return TagView(False, f"{tag.name} is out of the frustum of {camera.name} (corner at pixel "
                                  f"({_worst(u, camera.width):.0f}, {_worst(v, camera.height):.0f}) outside "
                                  f"{camera.width}x{camera.height})")
        # 3. size in the image.
        pixels = np.hypot(np.diff(np.append(u, u[0])), np.diff(np.append(v, v[0]))).min()
        if pixels < self.min_tag_pixels:
            return TagView(False, f"{tag.name} is too small in {camera.name} ({pixels:.0f} px < "
                                  f"{self.min_tag_pixels:g} px)", float(pixels))
        # 4. occlusion: a thin capsule along each line of sight.
        origin = T_world_camera.translation
        excluded = set(tag.carrier_geometries)
        corners_world = corners_tag @ T_world_tag.rotation.T + T_world_tag.translation
        for corner in corners_world:
            blocker = self._ray_blocker(origin, corner, excluded)
            if blocker is not None:
                return TagView(False, f"{tag.name} is occluded from {camera.name} by {blocker}", float(pixels))
        return TagView(True, "visible", float(pixels))

    def _ray_blocker(self, start: np.ndarray, end: np.ndarray, excluded: set[int]) -> str | None:
        direction = end - start
        length = float(np.linalg.norm(direction)) - RAY_END_MARGIN
        if length <= 0:
            return None
        z_axis = direction / np.linalg.norm(direction)
        rotation = _frame_with_z(z_axis)
        data = self.world.collision_data
        # Broad phase: geometries whose bounding sphere meets the segment.
        centres = np.array([data.oMg[i].act(self._centres[i]) for i in range(len(self.geometries))])
        along = np.clip((centres - start) @ z_axis, 0.0, length)
        closest = start + along[:, None] * z_axis
        near = np.linalg.norm(centres - closest, axis=1) <= self._radii + RAY_RADIUS
        candidates = [int(i) for i in np.flatnonzero(near) if int(i) not in excluded]
        if not candidates:
            return None
        capsule = coal.Capsule(RAY_RADIUS, length)
        pose = coal.Transform3s(rotation, start + z_axis * length / 2)
        for index in candidates:
            obj = self.geometries[index]
            placement = data.oMg[index]
            result = coal.CollisionResult()
            if coal.collide(capsule, pose, obj.geometry, coal.Transform3s(placement.rotation, placement.translation),
                            self.request, result):
                return obj.name
        return None

    def along(self, times: np.ndarray, qs: np.ndarray, camera: CameraInfo, tag_sets: list[list[TagInfo]],
              max_samples: int = 60) -> VisibilityReport:
        """Visibility along samples: at each sample, every set of ``tag_sets`` needs one visible tag."""
        count = len(times)
        picks = np.unique(np.linspace(0, count - 1, min(count, max_samples)).round().astype(int))
        flags = []
        seen_tags: set[str] = set()
        first_t = first_reason = None
        min_pixels = None
        for i in picks:
            self.world.update_geometry(qs[i])
            pin.updateFramePlacements(self.world.model, self.world.data)
            ok = True
            for tag_set in tag_sets:
                # The tag seen last time first: one visible tag per set is enough.
                order = sorted(tag_set, key=lambda t: t.name not in seen_tags)
                views = []
                for tag in order:
                    views.append(self.view(qs[i], camera, tag, update=False))
                    if views[-1].visible:
                        seen_tags.add(tag.name)
                        break
                if views and views[-1].visible:
                    min_pixels = views[-1].pixels if min_pixels is None else min(min_pixels, views[-1].pixels)
                    continue
                ok = False
                if first_reason is None:
                    first_t, first_reason = float(times[i]), "; ".join(v.reason for v in views)
            flags.append(ok)
        fraction = float(np.mean(flags)) if flags else 0.0
        return VisibilityReport(fraction, len(flags), first_t, first_reason, min_pixels, flags,
                                sorted(seen_tags))


def _worst(values: np.ndarray, limit: float) -> float:
    """The coordinate farthest outside ``[0, limit]``."""
    low, high = values.min(), values.max()
    return low if -low > high - limit else high


def _frame_with_z(z: np.ndarray) -> np.ndarray:
    """A rotation whose third column is the unit vector ``z``."""
    # x = e_x × z, or e_y × z when z is close to e_x
    x = np.array([0.0, -z[2], z[1]]) if abs(z[0]) < 0.9 else np.array([z[2], 0.0, -z[0]])
    x /= np.linalg.norm(x)
    y = np.array([z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]])
    return np.column_stack([x, y, z])
