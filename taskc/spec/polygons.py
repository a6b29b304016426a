"""Geometry checks of contact polygons: enough distinct vertices, planar, convex, simple.

A contact surface is a convex planar polygon whose normal follows the
right-hand rule of its vertex order (see :class:`~taskc.spec.models.ContactSurface`).
"""

from __future__ import annotations

import math

import numpy as np

#: Distance (m) a vertex may be off the polygon's plane, and the smallest edge/area accepted.
PLANARITY_TOLERANCE = 1e-6


def polygon_normal(vertices: np.ndarray) -> np.ndarray:
    """Newell's normal of a polygon: its direction follows the vertex order; its norm is 2 x area."""
    current, following = vertices, np.roll(vertices, -1, axis=0)
    return np.array([
        np.sum((current[:, 1] - following[:, 1]) * (current[:, 2] + following[:, 2])),
        np.sum((current[:, 2] - following[:, 2]) * (current[:, 0] + following[:, 0])),
        np.sum((current[:, 0] - following[:, 0]) * (current[:, 1] + following[:, 1])),
    ])


def polygon_problem(points: list[list[float]], tolerance: float = PLANARITY_TOLERANCE) -> tuple[str, str] | None:
    """``(message, hint)`` saying what is wrong with the polygon, or None when it is valid."""
    with np.errstate(all="ignore"):  # absurd coordinates (1e300) overflow: reported, not warned
        return _problem(np.asarray(points, dtype=float), tolerance)


def _problem(vertices: np.ndarray, tolerance: float) -> tuple[str, str] | None:
    count = len(vertices)
    for i in range(count):
        if np.linalg.norm(vertices[i] - vertices[i - 1]) <= tolerance:
            return (f"vertex {i} repeats vertex {(i - 1) % count}",
                    "remove the repeated vertex; a polygon needs 3 distinct vertices or more")
    normal = polygon_normal(vertices)
    doubled_area = float(np.linalg.norm(normal))
    if not math.isfinite(doubled_area):
        return "the polygon's coordinates are too large to compute with", "coordinates are in metres"
    if doubled_area <= tolerance:
        return "the polygon is degenerate (zero area: its vertices are on one line)", \
            "give at least 3 vertices that are not aligned"
    normal /= doubled_area
    centre = vertices.mean(axis=0)
    distances = np.abs((vertices - centre) @ normal)
    if distances.max() > tolerance:
        offset = f"{distances.max():.3g} m"
        return (f"the polygon is not planar: its vertices are up to {offset} off their common plane",
                f"all vertices must lie in one plane, within {tolerance:g} m")
    return _convexity_problem(vertices, normal, tolerance)


def _convexity_problem(vertices: np.ndarray, normal: np.ndarray, tolerance: float) -> tuple[str, str] | None:
    """Every turn must go the same way (about ``normal``) and the turns must add up to one revolution."""
    edges = np.roll(vertices, -1, axis=0) - vertices
    total_turn = 0.0
    for i in range(len(vertices)):
        before, after = edges[i - 1], edges[i]
        sine = float(np.cross(before, after) @ normal)  # |before| |after| sin(turn)
        if sine < -tolerance * float(np.linalg.norm(before) * np.linalg.norm(after)):
            return (f"the polygon is not convex: it turns inwards at vertex {i}",
                    "give the vertices of a convex polygon, in order around it")
        total_turn += math.atan2(sine, float(before @ after))
    if abs(total_turn - 2 * math.pi) > 1e-3:
        return ("the polygon is not simple: its edges cross (the vertices wind around more than once)",
                "give the vertices in order around the polygon")
    return None
