"""One definition of each tolerance and geometric test that planner, checker and compiler share.

Every stage that decides whether a configuration is valid asks this module, so that a plan
the planner emits passes ``taskc check`` and ``taskc compile`` by construction:

* **constraint error** (:func:`satisfied`): a set of constraints holds at ``q`` when the
  Euclidean norm of their stacked error is strictly below the spec's
  ``planner.error_threshold`` (HPP's criterion, 1e-4 by default). The projector stops on
  it, the planner accepts nodes and stored samples on it, the checker refuses what fails it.
* **inside a polygon** (:class:`PolygonEdges`): for a convex polygon, counter-clockwise seen
  from +z, with outward unit edge normals ``n_k`` and offsets ``c_k = n_k . v_k``, the
  *excess* of a point ``p`` with a margin ``m`` is ``max(0, max_k (n_k . p - c_k + m))``: 0
  exactly when ``p`` lies in the polygon shrunk by ``m`` (every edge moved inwards by
  ``m``), the distance to the nearest shrunk edge line outside (exact in the edge regions,
  a lower bound near the corners). It is the fourth row of the placement constraint.
* **support margin** (:func:`contact_radius`): an object's contact polygon lies inside the
  support polygon, whatever its yaw, when its centre (its frame origin) lies in the support
  polygon shrunk by the object polygon's radius ``r = max_i |v_i|`` (the disc of radius
  ``r`` about the centre covers the object polygon in every orientation). This is the
  margin the placement constraint uses: sufficient, yaw independent, and it keeps the
  constraint one smooth row; it is conservative by at most ``r`` minus the polygon's
  inradius (for a square of side ``a``: ``a (sqrt 2 - 1) / 2``).
* **contact distance** (:data:`CONTACT_DISTANCE`): how far from exact contact (height above
  the support, excess outside the shrunk polygon) the compiler still takes a held object
  to lie on a support when it reads the roles of a lift or a put from the geometry. It is
  larger than any error threshold a placement is projected to, so every placement the
  planner makes is recognised.

:func:`exceeds` formats a violated bound with enough digits that the excess shows.
"""

from __future__ import annotations

import itertools

import numpy as np

#: Metres: a held object whose contact polygon is this close to a support (height and
#: polygon excess) lies on it, for the compiler's reading of lift and put roles.
CONTACT_DISTANCE = 5e-3


def satisfied(residual: float, threshold: float) -> bool:
    """True when a stacked constraint error of norm ``residual`` is accepted under ``threshold``."""
    return residual < threshold


def exceeds(value: float, limit: float) -> str:
    """``"value > limit"`` (or ``>=``) with the fewest significant digits that tell them apart."""
    sign = ">" if value > limit else ">="
    for digits in range(3, 17):
        a, b = f"{value:.{digits}g}", f"{limit:.{digits}g}"
        if a != b:
            return f"{a} {sign} {b}"
    return f"{value!r} {sign} {limit!r}"


def contact_radius(vertices: np.ndarray) -> float:
    """Radius of an object contact polygon about its frame origin: ``max_i |v_i|`` (x, y)."""
    vertices = np.asarray(vertices, dtype=float)
    return float(np.max(np.linalg.norm(vertices[:, :2], axis=1)))


class PolygonEdges:
    """The edge lines of a convex counter-clockwise polygon (N x 2 vertices); see the module."""

    def __init__(self, vertices: np.ndarray):
        polygon = np.asarray(vertices, dtype=float)[:, :2]
        edges = np.roll(polygon, -1, axis=0) - polygon
        normals = np.column_stack([edges[:, 1], -edges[:, 0]])  # outward: counter-clockwise
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        self.vertices = polygon
        self.normals = normals
        self.offsets = np.einsum("ij,ij->i", normals, polygon)
        self._edges = [(float(n[0]), float(n[1]), float(c))
                       for n, c in zip(normals, self.offsets, strict=True)]

    def excess(self, xy, margin: float = 0.0) -> tuple[float, np.ndarray | None]:
        """``(excess, gradient)`` of the point ``xy`` with ``margin``; the gradient is None inside."""
        x, y = float(xy[0]), float(xy[1])
        best, best_k = 0.0, -1
        for k, (nx, ny, c) in enumerate(self._edges):
            signed = nx * x + ny * y - c + margin
            if signed > best:
                best, best_k = signed, k
        return best, (None if best_k < 0 else self.normals[best_k])

    def inradius(self) -> float:
        """The largest margin that leaves the shrunk polygon non-empty (Chebyshev radius).

        The linear programme ``max r`` subject to ``n_k . x + r <= c_k`` has an optimal
        vertex where three constraints are tight: solve each triple of edges' 3 x 3 system and
        keep the largest feasible ``r`` (polygons have a handful of edges).
        """
        count = len(self.offsets)
        rows = np.column_stack([self.normals, np.ones(count)])
        best = 0.0
        for triple in itertools.combinations(range(count), 3):
            a = rows[list(triple)]
            if abs(np.linalg.det(a)) < 1e-12:
                continue
            x = np.linalg.solve(a, self.offsets[list(triple)])
            if x[2] > best and np.all(rows @ x <= self.offsets + 1e-12):
                best = float(x[2])
        return best
