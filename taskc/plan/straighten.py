"""Straightening the held object's motion: a transport carries its object along a Cartesian line.

A transport found by the Manipulation RRT is a straight line in joint space between two arm
postures the search found independently (the preplacement at the start comes from the start
tree, the one at the goal from a goal tree): its gripper, hence the object, follows a curve
(the box of HPP's reference scene rises by several centimetres between its preplacements),
and the two postures are often on different inverse-kinematics branches of the 7-joint arm.
This pass (after the shortcut) replaces, where valid, a transport and the waypoints after it:

1. the transport: the gripper along the straight line from its start pose to its end pose,
   ``T(l)``: translation ``(1 - l) p_0 + l p_1`` in the world, rotation on its geodesic, for
   ``l = k / n``, points at most ``CARTESIAN_STEP`` (1 cm) / ``ANGLE_STEP`` (0.05 rad) apart,
   each the damped least squares inverse kinematics of the gripper's pose (LOCAL frame
   Jacobian) continued from the previous point: the arm stays on the branch it starts on;
   the object follows its gripper (:meth:`Leaf.follow`), so the piece stays on its leaf;
2. the waypoints after it up to the next free motion (put, release): the same gripper poses
   as before, solved again on that branch, each checked in its state and on its leaf, joined
   by the planner's straight pieces (projected where the leaf needs it: the vertical put);
3. the free motion after the release: a straight piece to its unchanged end.

Kept only when every piece is valid (inverse kinematics converged, consecutive points at
most ``MAX_JOINT_STEP`` apart in every joint, joint limits, the planner's continuous
collision validation) and no length grows: arm joint path, gripper path and every object's
path over the replaced pieces (:func:`taskc.plan.postprocess.path_metrics`). Only a transport
by one gripper on a leaf that needs no projection is a candidate (a closed chain keeps its
path).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from taskc.plan.mrrt import Piece

#: Kinds of transition a transport (or a free motion) is made of.
TRANSPORT_KINDS = ("other", "loop")
#: Largest gripper translation (m) / rotation (rad) between two points of a straightened piece.
CARTESIAN_STEP, ANGLE_STEP = 0.01, 0.05
#: A point converges when every gripper's pose error (norm of the SE(3) log) is below this.
POSE_TOLERANCE = 1e-5
#: Largest joint step (rad) between consecutive points: above, the inverse kinematics jumped.
MAX_JOINT_STEP = 0.1
IK_ITERATIONS, IK_DAMPING = 30, 1e-6
#: Share of the way toward the joint-space line taken in the redundancy per iteration.
NULL_GAIN = 0.5
#: The self-motion stops when its step is below this (rad).
NULL_TOLERANCE = 1e-4


def _geodesic(start: pin.SE3, end: pin.SE3, lam: float) -> pin.SE3:
    """Pose at ``lam`` of the Cartesian line: translation linear in the world, rotation on its
    geodesic."""
    rotation = start.rotation @ pin.exp3(lam * pin.log3(start.rotation.T @ end.rotation))
    return pin.SE3(rotation, (1.0 - lam) * start.translation + lam * end.translation)


class _GripperIK:
    """Damped least squares on the poses of ``frames`` over the robots' active joints."""

    def __init__(self, world, robot_v: np.ndarray, frames: list[int]):
        self.model, self.data = world.model, world.model.createData()
        self.robot_v, self.frames = robot_v, frames

    def poses(self, q: np.ndarray) -> list[pin.SE3]:
        pin.framesForwardKinematics(self.model, self.data, q)
        return [self.data.oMf[f].copy() for f in self.frames]

    def solve(self, q: np.ndarray, targets: list[pin.SE3], rest: np.ndarray) -> np.ndarray | None:
        """Joints with the grippers at ``targets``, from ``q``; the redundancy (the self-motion
        of a 7-joint arm) is spent moving toward ``rest``: ``dq = J+ e + (I - J+ J) g (rest - q)``."""
        model, data = self.model, self.data
        q = q.copy()
        for _ in range(IK_ITERATIONS):
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            errors = [pin.log6(data.oMf[f].actInv(t)).vector for f, t in zip(self.frames, targets, strict=True)]
            J = np.vstack([pin.getFrameJacobian(model, data, f, pin.LOCAL)[:, self.robot_v]
                           for f in self.frames])
            e = np.concatenate(errors)
            toward = NULL_GAIN * pin.difference(model, q, rest)[self.robot_v]
            self_motion = toward - np.linalg.pinv(J) @ (J @ toward)
            if float(np.linalg.norm(e)) < POSE_TOLERANCE and float(np.linalg.norm(self_motion)) < NULL_TOLERANCE:
                return q
            damped = J.T @ np.linalg.inv(J @ J.T + IK_DAMPING * np.eye(len(e)))
            step = np.zeros(model.nv)
            step[self.robot_v] = damped @ e + self_motion
            q = pin.integrate(model, q, step)
        return q if float(np.linalg.norm(e)) < POSE_TOLERANCE else None


def _candidate(planner, transition, leaf) -> bool:
    return transition.kind in TRANSPORT_KINDS and bool(leaf.grasped) and not leaf.needs_projection


def _march(planner, transition, leaf, qa, end_pose: pin.SE3, ik: _GripperIK) -> Piece | None:
    """The gripper carried along the Cartesian line from its pose at ``qa`` to ``end_pose``,
    continuing the inverse kinematics from ``qa`` (the arm stays on ``qa``'s branch)."""
    model = planner.world.model
    start = ik.poses(qa)[0]
    n = max(2, math.ceil(float(np.linalg.norm(end_pose.translation - start.translation)) / CARTESIAN_STEP),
            math.ceil(float(np.linalg.norm(pin.log3(start.rotation.T @ end_pose.rotation))) / ANGLE_STEP))
    qs = [np.array(qa, dtype=float)]
    for k in range(1, n + 1):
        q = ik.solve(qs[-1], [_geodesic(start, end_pose, k / n)], qs[-1])
        if q is None or not planner.world.within_limits(q):
            return None
        q = leaf.follow(q)
        if np.max(np.abs(pin.difference(model, qs[-1], q))) > MAX_JOINT_STEP:
            return None
        qs.append(q)
    planner.validator.use_leaf(leaf.grasped)
    if planner.validator.path_collision(qs, leaf.follow):
        return None
    return Piece(transition.name, qs, [k / n for k in range(n + 1)])


def _tail_end(planner, pieces: list[Piece], k: int) -> int | None:
    """Index of the first free motion (nothing grasped) after piece ``k``, if any."""
    for m in range(k + 1, len(pieces)):
        transition = planner.graph.transitions[pieces[m].transition]
        if transition.kind in TRANSPORT_KINDS:
            return m if not planner._grasped[transition.containing_state] else None
    return None


def _retarget(planner, pieces: list[Piece], k: int, m: int) -> list[Piece] | None:
    """Pieces ``k..m`` again with the transport ``k`` carried along its Cartesian line on the
    branch of its start, and the waypoints after it (put, release) solved again on that branch
    for the same gripper poses, up to the free motion ``m`` (its end kept)."""
    from taskc.plan.detours import straight_piece

    graph, world = planner.graph, planner.world
    transport = graph.transitions[pieces[k].transition]
    leaf = planner._leaf(transport, pieces[k].qs[0])
    grippers = set(leaf.grasped.values())
    if len(grippers) != 1 or len(pieces[k].qs) != 2 or not _candidate(planner, transport, leaf):
        return None
    ik = _GripperIK(world, planner.context.robot_v_index, [world.grippers[grippers.pop()].frame_id])
    march = _march(planner, transport, leaf, pieces[k].qs[0], ik.poses(pieces[k].qs[-1])[0], ik)
    if march is None:
        return None
    out, q = [march], march.qs[-1]
    for piece in pieces[k + 1:m]:
        transition = graph.transitions[piece.transition]
        leaf = planner._leaf(transition, q)
        end = ik.solve(q, ik.poses(piece.qs[-1]), q)
        if end is None:
            return None
        end = leaf.follow(end)
        if planner._residual(transition.target, end) >= planner.threshold or not leaf.holds(end):
            return None
        new = straight_piece(planner, transition, leaf, q, end)
        if new is None:
            return None
        out.append(new)
        q = end
    free = graph.transitions[pieces[m].transition]
    last = straight_piece(planner, free, planner._leaf(free, q), q, pieces[m].qs[-1])
    return None if last is None else [*out, last]


def straighten_transports(planner, pieces: list[Piece], follow_of) -> tuple[list[Piece], int]:
    """Every candidate transport carried along its Cartesian line, with the waypoints after it
    solved again (:func:`_retarget`), when valid and no length is longer (arm joints, gripper
    path, every object's path, :func:`taskc.plan.postprocess.path_metrics` over the pieces
    replaced); returns (pieces, how many transports were straightened)."""
    from taskc.plan.postprocess import path_metrics

    pieces, count, k = list(pieces), 0, 0
    while k < len(pieces):
        transition = planner.graph.transitions[pieces[k].transition]
        m = _tail_end(planner, pieces, k) if transition.kind in TRANSPORT_KINDS else None
        new = _retarget(planner, pieces, k, m) if m is not None else None
        if new is not None:
            before = path_metrics(planner.world, pieces[k:m + 1], follow_of)
            after = path_metrics(planner.world, new, follow_of)
            if _no_longer(after, before):
                pieces[k:m + 1] = new
                count += 1
                k += len(new) - 1
        k += 1
    return pieces, count


def _no_longer(after: dict, before: dict) -> bool:
    lengths = [(after[key], before[key]) for key in ("arm_path_length_rad", "tcp_path_length_m")]
    lengths += [(after["object_path_length_m"][name], length)
                for name, length in before["object_path_length_m"].items()]
    return all(a <= b + 1e-9 for a, b in lengths)
