"""Numerical constraints of the constraint graph, one class per kind, with analytical Jacobians.

Every constraint is a function ``value: C -> R^dim`` of the world configuration
``q`` with a Jacobian ``(dim, nv)`` with respect to the world's velocity ``v``
(Pinocchio's tangent space: ``q' = pin.integrate(model, q, v)``; a free-flyer's
``v`` is its body twist in its LOCAL frame). The *error* of a constraint is
``difference(value(q), rhs)``, which is ``value(q) - rhs`` except on rows that
are angles, where the difference is wrapped to (-pi, pi]. The right-hand side
``rhs`` is zero unless stated (a leaf constraint gets it from the start
configuration of a transition: ``rhs_of(q)``).

SE(3)-valued constraints (:class:`RelativePose`) are *Lie-group errors*: their
value is already the logarithm of the pose error with respect to their target, so
their right-hand side is zero and ``error(q) = value(q)``.

Frames: Pinocchio frame Jacobians are taken in the frame's LOCAL frame
(``pin.getFrameJacobian(model, data, frame, pin.LOCAL)``): the body twist of
``T_world_frame``. For ``X = A^{-1} B`` the body twist of ``X`` is
``J_B - Ad(X^{-1}) J_A`` (both LOCAL); the classes below build on that identity.

Evaluation is split in two for speed: :meth:`Constraint.compute` reads a
``pin.Data`` on which :func:`update_kinematics` has run (frame placements and
joint Jacobians at ``q``), so that the projector computes the kinematics once per
iteration for all constraints. :meth:`Constraint.value` and
:meth:`Constraint.jacobian` do it themselves, for convenience and tests.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from taskc.graph.tolerances import PolygonEdges, satisfied

LOCAL = pin.ReferenceFrame.LOCAL

#: Rotation of pi about x: turns a surface frame (z out of its owner) into one whose z points into it.
FLIP = pin.SE3(np.diag([1.0, -1.0, -1.0]), np.zeros(3))
_FLIP_AD_INV = FLIP.toActionMatrixInverse()


def update_kinematics(model: pin.Model, data: pin.Data, q: np.ndarray) -> None:
    """Joint placements, joint Jacobians and frame placements at ``q`` (what :meth:`compute` reads)."""
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)


def _wrap(angle):
    return (angle + np.pi) % (2 * np.pi) - np.pi


class Constraint:
    """Base class: ``name``, ``kind``, ``dim``; see the module docstring for the conventions.

    ``angular`` (bool per row) marks rows whose difference is wrapped to (-pi, pi].
    ``is_leaf`` is True for constraints whose right-hand side is a leaf parameter
    (complements): their ``rhs_of(q)`` is what a transition keeps constant.
    """

    kind = "constraint"
    is_leaf = False

    def __init__(self, name: str, model: pin.Model, dim: int):
        self.name = name
        self.model = model
        self.dim = dim
        self.angular = np.zeros(dim, dtype=bool)
        self._data = None

    # ---------------------------------------------------------------- evaluation

    def compute(self, data: pin.Data) -> tuple[np.ndarray, np.ndarray]:
        """``(value, jacobian)`` from ``data`` updated by :func:`update_kinematics`."""
        raise NotImplementedError

    def _updated(self, q: np.ndarray) -> pin.Data:
        if self._data is None:
            self._data = self.model.createData()
        update_kinematics(self.model, self._data, q)
        return self._data

    def value(self, q: np.ndarray) -> np.ndarray:
        return self.compute(self._updated(q))[0]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """``d value / d v`` at ``q``, shape ``(dim, nv)``."""
        return self.compute(self._updated(q))[1]

    def difference(self, value: np.ndarray, rhs: np.ndarray | None) -> np.ndarray:
        """``value - rhs`` with angular rows wrapped; ``rhs=None`` means zero."""
        if rhs is None:
            return value
        error = value - rhs
        if self.angular.any():
            error[self.angular] = _wrap(error[self.angular])
        return error

    def error(self, q: np.ndarray, rhs: np.ndarray | None = None) -> np.ndarray:
        return self.difference(self.value(q), rhs)

    def rhs_of(self, q: np.ndarray) -> np.ndarray:
        """The right-hand side that makes ``q`` satisfy this constraint exactly (its leaf parameter)."""
        return self.value(q).copy()

    def satisfied(self, q: np.ndarray, threshold: float = 1e-4, rhs: np.ndarray | None = None) -> bool:
        return satisfied(float(np.linalg.norm(self.error(q, rhs))), threshold)

    def to_json(self) -> dict:
        return {"name": self.name, "kind": self.kind, "dim": self.dim, "leaf": self.is_leaf}

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, dim={self.dim})"


# --------------------------------------------------------------------------- relative pose


class RelativePose(Constraint):
    """Pose of frame ``b`` in frame ``a`` equals ``target`` (on the rows of ``mask``).

    Let ``X = target^{-1} · T_world_a^{-1} · T_world_b`` (identity when satisfied).
    With a full mask the value is ``log6(X)`` (6 rows: translation then rotation,
    Pinocchio's order), Jacobian ``Jlog6(X) · (J_b - Ad(X_ab^{-1}) J_a)`` with
    ``X_ab = T_world_a^{-1} T_world_b`` and ``J_a``, ``J_b`` the LOCAL frame
    Jacobians. With a partial mask the value is ``[p(X); log3(R(X))]`` restricted
    to the masked rows (translation and rotation vector expressed in the target
    frame, which is the frame of ``b`` at the solution), Jacobian
    ``diag(R(X), Jlog3(R(X))) · (J_b - Ad(X_ab^{-1}) J_a)``: exact for a handle
    free to rotate about one axis (the rotation vector is then along that axis).
    A complement whose free rows hold the whole rotation vector (``free_rotation``) takes its
    difference on SO(3) (:meth:`difference`) and returns, for those rows, the Jacobian of that
    error at its zero (``J_w``, the angular rows of the body twist), not ``d log3 / dv``.

    Used for grasp (``a`` = gripper, ``b`` = handle, target identity) and pregrasp
    (target = translation by ``(gripper clearance + handle clearance) · approach``).
    :meth:`complement` gives the rows the mask leaves free, as a leaf constraint.
    """

    kind = "relative-pose"

    def __init__(self, name: str, model: pin.Model, frame_a: int, frame_b: int,
                 target: pin.SE3 | None = None, mask=(True,) * 6, kind: str | None = None,
                 complement_of: bool = False):
        self.mask = np.array(mask, dtype=bool)
        self.rows = np.flatnonzero(~self.mask if complement_of else self.mask)
        self.full = bool(self.mask.all()) and not complement_of
        super().__init__(name, model, len(self.rows))
        if complement_of:
            self.angular = self.rows >= 3
            self.is_leaf = True
        #: the free rows hold the whole rotation vector: their difference is taken on SO(3)
        self.free_rotation = complement_of and int(np.count_nonzero(self.rows >= 3)) == 3
        if kind is not None:
            self.kind = kind
        self.frame_a = frame_a
        self.frame_b = frame_b
        self.target = pin.SE3.Identity() if target is None else pin.SE3(target)
        self.target_inverse = self.target.inverse()

    def compute(self, data):
        oMa, oMb = data.oMf[self.frame_a], data.oMf[self.frame_b]
        aMb = oMa.actInv(oMb)
        X = self.target_inverse * aMb
        J = pin.getFrameJacobian(self.model, data, self.frame_b, LOCAL)
        if self.frame_a != 0:  # the universe frame (a foot on the ground) does not move: J_a = 0
            J -= aMb.toActionMatrixInverse() @ pin.getFrameJacobian(self.model, data, self.frame_a, LOCAL)
        if self.full:
            return pin.log6(X).vector, pin.Jlog6(X) @ J
        R = X.rotation
        value = np.concatenate([X.translation, pin.log3(R)])
        jac = np.empty((6, J.shape[1]))
        jac[:3] = R @ J[:3]
        # a free rotation's error log3(exp3(w_rhs)^T R) (:meth:`difference`) has the Jacobian
        # Jlog3(error) J_w, J_w at its zero: what Newton needs, also at angle pi
        jac[3:] = J[3:] if self.free_rotation else pin.Jlog3(R) @ J[3:]
        return value[self.rows], jac[self.rows]

    def difference(self, value: np.ndarray, rhs: np.ndarray | None) -> np.ndarray:
        """``value - rhs``; on a complement whose free rows are the whole rotation vector ``w``
        (a handle free to turn about every axis, e.g. a sphere on a magnet), the rotation rows are
        ``log3(exp3(w_rhs)^T exp3(w))`` instead: ``log3`` jumps between ``pi a`` and ``-pi a`` at
        angle pi, where a row-wise wrap of ``w - w_rhs`` is wrong unless ``a`` is a coordinate axis
        (the same rotation then read as an error of up to 2.6 rad). One free rotation row
        (the rotation vector along that axis) is an angle and is wrapped as before."""
        if rhs is None or not self.free_rotation:
            return super().difference(value, rhs)
        error = value - rhs
        rotation = self.angular
        error[rotation] = pin.log3(pin.exp3(rhs[rotation]).T @ pin.exp3(value[rotation]))
        return error

    def complement(self, name: str) -> RelativePose | None:
        """The free rows of a masked relative pose (None when the mask is full): a leaf constraint."""
        if self.mask.all():
            return None
        return RelativePose(name, self.model, self.frame_a, self.frame_b, self.target, self.mask,
                            kind="grasp-complement", complement_of=True)

    def to_json(self):
        out = super().to_json()
        out.update({
            "frame_a": self.model.frames[self.frame_a].name,
            "frame_b": self.model.frames[self.frame_b].name,
            "target": {"position": [float(x) for x in self.target.translation],
                       "quaternion": [float(x) for x in pin.Quaternion(self.target.rotation).coeffs()]},
            "mask": [bool(m) for m in self.mask],
            "rows": [int(r) for r in self.rows],
        })
        return out


# --------------------------------------------------------------------------- placement


class _SurfacePair:
    """An object contact polygon (frame ``o``) on a support polygon (frame ``e``, vertices ``polygon``).

    ``margin`` (metres) shrinks the support polygon for the object's centre: the object
    polygon's radius (:func:`~taskc.graph.tolerances.contact_radius`), so that the whole
    object polygon lies on the support, not only its centre.
    """

    def __init__(self, object_surface: str, support_surface: str, frame_o: int, frame_e: int,
                 polygon: np.ndarray, support_moves: bool, margin: float = 0.0):
        self.object_surface = object_surface
        self.support_surface = support_surface
        self.frame_o = frame_o
        self.frame_e = frame_e
        self.support_moves = support_moves
        self.edges = PolygonEdges(polygon)
        self.polygon = self.edges.vertices
        self.margin = float(margin)

    def relative(self, model, data):
        """``M = T_world_e^{-1} T_world_o · FLIP`` and the body-twist Jacobian of ``M`` (6, nv).

        ``M`` is the flipped object-surface frame (z into the object) in the support
        frame: in a placement it is a planar pose ``(x, y, height, Rz(yaw))``.
        """
        oMe, oMo = data.oMf[self.frame_e], data.oMf[self.frame_o]
        eMo = oMe.actInv(oMo)
        M = eMo * FLIP
        J = _FLIP_AD_INV @ pin.getFrameJacobian(model, data, self.frame_o, LOCAL)
        if self.support_moves:
            J -= M.toActionMatrixInverse() @ pin.getFrameJacobian(model, data, self.frame_e, LOCAL)
        return M, J

    def outside(self, xy) -> tuple[float, np.ndarray | None]:
        """How far the centre ``xy`` is outside the support polygon shrunk by the margin, and its
        gradient (None inside): :meth:`~taskc.graph.tolerances.PolygonEdges.excess`."""
        return self.edges.excess(xy, self.margin)


class Placement(Constraint):
    """An object in placement: one of its contact polygons on a support polygon (paper II-B).

    For the pair ``(o, e)`` (object surface frame ``o``, support surface frame
    ``e``, both z out of their owner), let ``M = T_e^{-1} T_o FLIP`` =
    ``(R, p)``. The value (4 rows) is::

        [ p_z - height,  log3(R)_x,  log3(R)_y,  outside(p_x, p_y) ]

    i.e. the two polygons are in parallel planes ``height`` apart (``height`` =
    the placement margin, or margin + preplacement distance for a preplacement),
    with opposite normals (``R`` is a rotation about z exactly when the x, y
    components of its rotation vector vanish), and the object polygon's centre
    (its frame origin) is inside the support polygon shrunk by the object polygon's
    radius, so that the whole object polygon lies on the support in any yaw
    (``outside`` is 0 inside, the distance to the nearest shrunk edge line outside;
    :mod:`taskc.graph.tolerances`). Jacobian: with ``(v, w)`` the
    body twist of ``M``, ``dp = R v`` and ``dlog3 = Jlog3(R) w``.

    With several candidate pairs (several object surfaces or supports), the pair
    with the smallest error is used at each evaluation (as HPP's convex-shape contact).
    """

    kind = "placement"

    def __init__(self, name: str, model: pin.Model, obj: str, pairs: list[_SurfacePair], height: float,
                 kind: str | None = None):
        super().__init__(name, model, 4)
        if kind is not None:
            self.kind = kind
        self.object = obj
        self.pairs = pairs
        self.height = float(height)

    def _pair_value(self, pair, data):
        M, J = pair.relative(self.model, data)
        R, p = M.rotation, M.translation
        rotation = pin.log3(R)
        out, gradient = pair.outside(p)
        value = np.array([p[2] - self.height, rotation[0], rotation[1], out])
        return value, M, J, gradient

    def compute(self, data):
        if len(self.pairs) == 1:
            pair = self.pairs[0]
            return self._finish(*self._pair_value(pair, data))
        best = None
        for pair in self.pairs:
            result = self._pair_value(pair, data)
            norm = result[0] @ result[0]
            if best is None or norm < best[0]:
                best = (norm, result)
        return self._finish(*best[1])

    def _finish(self, value, M, J, gradient):
        R = M.rotation
        dp = R @ J[:3]
        jac = np.empty((4, J.shape[1]))
        jac[0] = dp[2]
        jac[1:3] = (pin.Jlog3(R) @ J[3:])[:2]
        if gradient is not None:
            jac[3] = gradient @ dp[:2]
        else:
            jac[3] = 0.0
        return value, jac

    def pair_rows(self, index: int, data):
        """Value and Jacobian on pair ``index`` whatever its error (the planner aims at a pair)."""
        return self._finish(*self._pair_value(self.pairs[index], data))

    def active_pair(self, data) -> int:
        """Index of the pair the constraint uses at the configuration of ``data``."""
        norms = [float(np.dot(v, v)) for v in (self._pair_value(p, data)[0] for p in self.pairs)]
        return int(np.argmin(norms))

    def complement(self, name: str) -> PlacementComplement:
        return PlacementComplement(name, self)

    def to_json(self):
        out = super().to_json()
        out.update({
            "object": self.object,
            "height": self.height,
            "pairs": [[p.object_surface, p.support_surface] for p in self.pairs],
        })
        return out


class PlacementComplement(Constraint):
    """The leaf parameter of a placement: where the object sits in its support polygon.

    With ``M = T_e^{-1} T_o FLIP = (R, p)`` as in :class:`Placement`, the value is
    ``[p_x, p_y, yaw]`` with ``yaw = atan2(R_10, R_00)`` (wrapped difference).
    Jacobian of yaw for a body twist ``w`` of ``M`` (``dR = R [w]x``):
    ``dR_00 = R_01 w_z - R_02 w_y``, ``dR_10 = R_11 w_z - R_12 w_y``,
    ``dyaw = (R_00 dR_10 - R_10 dR_00) / (R_00^2 + R_10^2)``.

    With several candidate pairs, the value is ``[pair, p_x, p_y, yaw]``: the
    index of the pair in use is a discrete part of the leaf (its Jacobian row is 0).
    """

    kind = "placement-complement"
    is_leaf = True

    def __init__(self, name: str, placement: Placement):
        multi = len(placement.pairs) > 1
        super().__init__(name, placement.model, 4 if multi else 3)
        self.placement = placement
        self.multi = multi
        self.angular[-1] = True

    def compute(self, data):
        placement = self.placement
        return self.pair_rows(placement.active_pair(data) if self.multi else 0, data)

    def pair_rows(self, index: int, data):
        """Value and Jacobian on pair ``index`` (the active one in :meth:`compute`)."""
        placement = self.placement
        M, J = placement.pairs[index].relative(self.model, data)
        R, p = M.rotation, M.translation
        dp = R @ J[:3]
        w = J[3:]
        d00 = R[0, 1] * w[2] - R[0, 2] * w[1]
        d10 = R[1, 1] * w[2] - R[1, 2] * w[1]
        norm = R[0, 0] ** 2 + R[1, 0] ** 2
        yaw_row = (R[0, 0] * d10 - R[1, 0] * d00) / max(norm, 1e-12)
        yaw = math.atan2(R[1, 0], R[0, 0])
        if self.multi:
            return np.array([float(index), p[0], p[1], yaw]), np.vstack([np.zeros(J.shape[1]), dp[:2], yaw_row])
        return np.array([p[0], p[1], yaw]), np.vstack([dp[:2], yaw_row])

    def to_json(self):
        out = super().to_json()
        out.update({"of": self.placement.name})
        return out
