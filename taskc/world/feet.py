"""Feet of a legged (floating-base) robot: the sole frame and the sole polygon of each foot.

A foot is a link named in ``robots[].feet``; its *sole frame* is that link's frame, taken
with z along the outward normal of the ground it stands on (up) and its origin on the sole
(TALOS's ``left_sole_link`` / ``right_sole_link`` are such frames). The *sole polygon* is
what of the foot touches the ground, in the sole frame's x-y plane: the convex hull of the
corners of the foot's collision geometries (boxes exactly; other shapes by the corners of
their local bounding box) that lie within :data:`SOLE_THICKNESS` of the lowest corner.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from taskc.errors import WorldError

#: Metres: corners of the foot's collision geometry this close to its lowest corner are on the sole.
SOLE_THICKNESS = 0.02


@dataclass(frozen=True)
class FootInfo:
    """One foot: ``name`` ``"<robot>/<link>"``, its sole frame, its sole polygon (N x 2, counter-clockwise,
    in the sole frame)."""

    name: str
    robot: str
    frame_id: int
    polygon: np.ndarray


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull of 2-D points (Andrew's monotone chain), collinear points dropped."""
    pts = sorted({(round(float(x), 9), round(float(y), 9)) for x, y in np.asarray(points)[:, :2]})
    if len(pts) < 3:
        return np.array(pts, dtype=float)

    def half(sequence):
        chain: list[tuple[float, float]] = []
        for p in sequence:
            while len(chain) >= 2 and _cross(chain[-2], chain[-1], p) <= 0:
                chain.pop()
            chain.append(p)
        return chain[:-1]

    return np.array(half(pts) + half(reversed(pts)), dtype=float)


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _corners(geometry_object: pin.GeometryObject) -> np.ndarray:
    """Corners (8 x 3) of a geometry in its parent joint's frame: a box's own, else its local AABB's."""
    geometry = geometry_object.geometry
    if type(geometry).__name__ == "Box":
        low, high = -np.asarray(geometry.halfSide), np.asarray(geometry.halfSide)
    else:
        geometry.computeLocalAABB()
        low, high = np.asarray(geometry.aabb_local.min_), np.asarray(geometry.aabb_local.max_)
    corners = np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1]) for z in (low[2], high[2])])
    return np.array([geometry_object.placement.act(c) for c in corners])


def foot_info(robot: str, link: str, model: pin.Model, collision: pin.GeometryModel) -> FootInfo:
    """The :class:`FootInfo` of ``link`` of ``robot`` (raises :class:`WorldError` when it has no collision
    geometry to stand on)."""
    name = f"{robot}/{link}"
    if not model.existFrame(name):
        raise WorldError(f"robot `{robot}`: foot `{link}` is no link of its URDF")
    frame_id = model.getFrameId(name)
    frame = model.frames[frame_id]
    corners = [_corners(g) for g in collision.geometryObjects if g.parentJoint == frame.parentJoint]
    if not corners:
        raise WorldError(f"robot `{robot}`: foot `{link}` carries no collision geometry (its sole is unknown)")
    placement = frame.placement  # sole frame in the joint frame
    in_sole = (np.vstack(corners) - placement.translation) @ placement.rotation  # corners in the sole frame
    lowest = in_sole[:, 2].min()
    sole = in_sole[in_sole[:, 2] <= lowest + SOLE_THICKNESS]
    polygon = convex_hull(sole[:, :2])
    if len(polygon) < 3:
        raise WorldError(f"robot `{robot}`: the sole of foot `{link}` has no area")
    return FootInfo(name, robot, frame_id, polygon)
