"""Initial and goal placements that lie on a support but too close to its edge (no kinematics).

An object surface rests on an environment surface when the two polygons are in one plane
with opposite normals and the object polygon's centre lies in the support polygon shrunk
by the object polygon's radius ``r = max_i |v_i - c|`` (the whole polygon on the support,
in any yaw). The test is the graph's own (:mod:`taskc.graph.tolerances`: the excess of the
centre over the shrunk polygon, the same tolerance ``max(error_threshold,
position_tolerance)``); here it runs on the spec alone, so ``taskc validate`` refuses what
``taskc graph`` would.

Only placements that sit on some environment surface (height within
:data:`~taskc.graph.tolerances.CONTACT_DISTANCE`, normals opposite within the goal's
orientation tolerance) are judged: an object resting on another object, or nowhere, is left
to ``taskc graph``, which knows the other objects' poses.
"""

from __future__ import annotations

import numpy as np

from taskc.graph.tolerances import CONTACT_DISTANCE, PolygonEdges
from taskc.spec.models import Pose, Spec
from taskc.spec.polygons import polygon_normal, polygon_problem


def rotation_matrix(pose: Pose) -> np.ndarray:
    """Rotation of ``pose`` (unit quaternion [x, y, z, w]) as a 3 x 3 matrix."""
    x, y, z, w = pose.quaternion()
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _frame(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(centroid, rotation with z along the right-hand normal), as the world builds surface frames."""
    centre = points.mean(axis=0)
    normal = polygon_normal(points)
    z_axis = normal / np.linalg.norm(normal)
    x_axis = points[0] - centre
    x_axis = x_axis - z_axis * x_axis.dot(z_axis)
    x_axis /= np.linalg.norm(x_axis)
    return centre, np.column_stack([x_axis, np.cross(z_axis, x_axis), z_axis])


def edge_excess(spec: Spec, name: str, pose: Pose) -> list[tuple[str, str, float, float]]:
    """``[(object surface, support, excess, radius)]`` for each support the object rests on too near its edge.

    Empty when some surface pair holds (within tolerance), or when the object rests on no
    environment surface at all (height or tilt off): that is the graph's to report.
    """
    obj = next((o for o in spec.objects if o.name == name), None)
    if obj is None or not obj.contact_surfaces or not spec.environment.contact_surfaces:
        return []
    tolerance = max(spec.planner.error_threshold, spec.task.goal.position_tolerance)
    cos_tilt = np.cos(spec.task.goal.orientation_tolerance)
    rotation, position = rotation_matrix(pose), np.asarray(pose.position, dtype=float)
    near_edge = []
    supports = [s for s in spec.environment.contact_surfaces if polygon_problem(s.polygon) is None]
    for surface in obj.contact_surfaces:
        if polygon_problem(surface.polygon) is not None:
            continue  # reported by check_polygons
        points = np.asarray(surface.polygon, dtype=float) @ rotation.T + position
        centre, frame = _frame(points)
        radius = float(np.max(np.linalg.norm(points - centre, axis=1)))
        for support in supports:
            s_centre, s_frame = _frame(np.asarray(support.polygon, dtype=float))
            if frame[:, 2] @ s_frame[:, 2] > -cos_tilt:
                continue  # not facing each other
            if abs((centre - s_centre) @ s_frame[:, 2]) > CONTACT_DISTANCE:
                continue  # not in the support's plane
            local = (np.asarray(support.polygon, dtype=float) - s_centre) @ s_frame
            edges = PolygonEdges(local[:, :2])
            if radius > edges.inradius():
                continue  # too small to hold this polygon at all: not a candidate (as in the graph)
            excess, _ = edges.excess(((centre - s_centre) @ s_frame)[:2], radius)
            if excess <= tolerance:
                return []
            near_edge.append((surface.name, support.name, excess, radius))
    return near_edge
