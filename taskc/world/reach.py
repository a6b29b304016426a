"""A starting spec for a robot taskc does not know, worked out from its URDF's kinematics.

``taskc init --robot my_arm.urdf`` needs what :class:`~taskc.spec.starter.Starter`
holds for a built-in robot. From the URDF alone:

1. **Gripper**: the last link of the URDF's longest chain
   (:func:`~taskc.spec.starter.longest_chain`). Its approach direction points away from
   the arm (from the nearest joint origin up the chain to the link's origin); its frame,
   z along that direction, sits where the link's collision geometry ends along it (the
   face of a flange), so that a cube touched there does not enter the link. No finger
   joints: a bare tool frame.
2. **Scale**: the arm's length ``L``, the sum of the distances between successive joint
   origins from the first movable joint to the gripper frame (an upper bound on its
   reach). The cube stands at ``x = 0.5 L`` in front of the base, A and B at
   ``y = -/+ 0.35 x``; the table's top (z = 0, the base's height) runs from just past
   the base's own geometry to as far beyond the cube.
3. **Ready configuration**: damped least squares (damping ``1e-3``) on the gripper's
   position, to ``(x, 0, cube + 0.25 L)``, and on its z axis, to -z (pointing down):
   residual ``r = [p - p*, z + e_z]``, Jacobian ``[J_v; -[z]x J_w]``
   (``LOCAL_WORLD_ALIGNED``), q clipped to the joint limits at each step, and in the null
   space a pull towards the middle of the joint ranges (a posture away from the limits).
   Seeds: that middle configuration, then uniform random ones (seed 0). Of the
   solutions free of collisions (table, cube, itself) and away from the limits, the one
   closest to the middle configuration wins.

Each step can fail on an unusual robot; :func:`starter_for_urdf` then says which, and
the comment block of the written spec says what to edit.
"""

from __future__ import annotations

import math
import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from taskc.spec.loader import load_spec_text
from taskc.spec.starter import Starter, StarterError, longest_chain, spec_name, starter_text
from taskc.spec.urdf_info import read_urdf
from taskc.world.world import World, build_world

READY_SEEDS = 40
IK_ITERATIONS = 300
IK_DAMPING = 1e-3
IK_TOLERANCE = 1e-6
LIMIT_MARGIN = 0.05
POSTURE_GAIN = 0.2


def starter_for_urdf(urdf: Path, spec_path: Path) -> Starter:
    """The :class:`Starter` of the robot in ``urdf`` for a spec to be written at ``spec_path``."""
    urdf = urdf.resolve()
    spec_dir = spec_path.resolve().parent
    link = longest_chain(urdf)[-1]
    robot = spec_name(read_urdf(urdf).robot_name or urdf.stem)
    draft = Starter(robot=robot, about=f"from {urdf.name}", urdf=_file_reference(urdf, spec_dir),
                    gripper_link=link, gripper_position=(0.0, 0.0, 0.0),
                    gripper_about="", bodies=(link,), ready={})
    probe = _world(draft, spec_path)
    axis = _outward_axis(probe, f"{robot}/{link}")
    offset = _tool_offset(probe, f"{robot}/{link}", axis)
    length = _arm_length(probe, f"{robot}/gripper") + offset
    x = round(0.5 * length, 2)
    near = round(_base_extent(probe, robot) + 0.05, 2)
    if near >= x:
        raise StarterError(f"{urdf.name}: its base reaches {near - 0.05:.2f} m in front, as far "
                           f"as half its arm ({length:.2f} m): write the table by hand")
    cube = 0.05
    scene = Starter(
        robot=robot, about=f"from {urdf.name}", urdf=draft.urdf, gripper_link=link,
        gripper_position=tuple(float(round(c, 4)) for c in offset * axis),
        gripper_orientation=_z_onto(axis),
        gripper_about="where the link's geometry ends, away from the arm; z is the approach "
                      "direction",
        bodies=(link,), ready={}, cube=cube, handle_height=cube / 2 + 0.005,
        table_x=(near, round(2 * x - near, 2)), object_x=x, object_dy=round(0.35 * x, 2),
        edit=_EDIT_NOTES)
    world = _world(scene, spec_path)
    target = np.array([x, 0.0, round(cube + 0.25 * length, 2)])
    ready = _ready_configuration(world, robot, target)
    if ready is None:
        raise StarterError(
            f"{urdf.name}: found no collision-free configuration with `{link}` at "
            f"({x:.2f}, 0, {target[2]:.2f}) m, its z axis pointing down: start from "
            "`taskc init --robot panda` and replace the robot by hand")
    lower, upper = world.model.lowerPositionLimit, world.model.upperPositionLimit
    values = {name: _rounded_within(ready[i], lower[i], upper[i])
              for name, i in zip(world.robot_joint_names[robot], world.robot_q[robot], strict=True)}
    return replace(scene, ready=values)


def _rounded_within(value: float, lower: float, upper: float) -> float:
    """``value`` to 4 decimals (0.1 mrad), never rounded past a joint limit."""
    inside_lower = math.ceil(lower * 1e4) / 1e4 if math.isfinite(lower) else -math.inf
    inside_upper = math.floor(upper * 1e4) / 1e4 if math.isfinite(upper) else math.inf
    return min(max(round(float(value), 4), inside_lower), inside_upper)


_EDIT_NOTES = (
    "Made from a URDF taskc does not know; check and edit:",
    "* gripper: its link is the last of the URDF's longest chain, its frame where that link's",
    "  geometry ends away from the arm, z pointing away (a bare flange): move it between your",
    "  fingers (z out of the hand, fingers closing along y), list the finger links in `bodies`",
    "  and the finger joints under `joints` (open and closed values) and in `locked_joints`;",
    "* the handles then go where the fingers close (see docs/spec-reference.md, handles):",
    "  here they sit 5 mm above the cube's top face, for a flange that must not enter it;",
    "* the ready configuration (task.initial.robots) was solved numerically: the gripper",
    "  above the table, pointing down.",
)


def _file_reference(path: Path, spec_dir: Path) -> str:
    """``path`` relative to the spec's directory when it lies under it, else absolute."""
    return os.path.relpath(path, spec_dir) if path.is_relative_to(spec_dir) else str(path)


def _world(starter: Starter, spec_path: Path) -> World:
    return build_world(load_spec_text(starter_text(starter, "probe"), spec_path))


def _outward_axis(world: World, link_frame: str) -> np.ndarray:
    """Unit vector, in the link frame, pointing away from the arm: the approach direction.

    The direction from the nearest joint origin up the chain that is not at the link's own
    origin (at least 1 cm away) to the link origin, at the neutral configuration; snapped
    to a coordinate axis when within 8 degrees of one.
    """
    model, data = world.model, world.model.createData()
    pin.framesForwardKinematics(model, data, world.initial_configuration())
    frame_id = model.getFrameId(link_frame)
    link = data.oMf[frame_id]
    joint = model.frames[frame_id].parentJoint
    while joint != 0:
        offset = link.translation - data.oMi[joint].translation
        if np.linalg.norm(offset) > 0.01:
            axis = link.rotation.T @ offset / np.linalg.norm(offset)
            nearest = np.argmax(np.abs(axis))
            if abs(axis[nearest]) > math.cos(math.radians(8)):
                axis = np.sign(axis[nearest]) * np.eye(3)[nearest]
            return axis
        joint = model.parents[joint]
    return np.array([0.0, 0.0, 1.0])


def _tool_offset(world: World, link_frame: str, axis: np.ndarray) -> float:
    """Largest extent along ``axis`` (link frame) of the link's collision geometry (0 if none)."""
    frame_id = world.model.getFrameId(link_frame)
    link_in_joint = world.model.frames[frame_id].placement
    top = 0.0
    for geometry in world.collision_model.geometryObjects:
        if geometry.parentFrame != frame_id:
            continue
        geometry.geometry.computeLocalAABB()
        box = geometry.geometry.aabb_local
        in_link = link_in_joint.actInv(geometry.placement)
        for corner in _corners(box.min_, box.max_):
            top = max(top, float(axis @ in_link.act(corner)))
    return top


def _z_onto(axis: np.ndarray) -> tuple[float, float, float, float] | None:
    """Quaternion [x, y, z, w] turning z onto ``axis`` (None: it is z already)."""
    if np.allclose(axis, [0.0, 0.0, 1.0]):
        return None
    if np.allclose(axis, [0.0, 0.0, -1.0]):
        return (1.0, 0.0, 0.0, 0.0)
    rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), axis)
    return tuple(float(round(c, 12)) for c in (rotation.x, rotation.y, rotation.z, rotation.w))


def _corners(low: np.ndarray, high: np.ndarray) -> list[np.ndarray]:
    return [np.array([(low, high)[i][0], (low, high)[j][1], (low, high)[k][2]])
            for i in (0, 1) for j in (0, 1) for k in (0, 1)]


def _arm_length(world: World, gripper_frame: str) -> float:
    """Sum of the distances between successive joint origins, first movable joint to gripper."""
    model = world.model
    frame = model.frames[model.getFrameId(gripper_frame)]
    length = float(np.linalg.norm(frame.placement.translation))
    joint = frame.parentJoint
    while model.parents[joint] != 0:
        length += float(np.linalg.norm(model.jointPlacements[joint].translation))
        joint = model.parents[joint]
    return length


def _base_extent(world: World, robot: str) -> float:
    """How far in front (+x) of the base the robot's geometry fixed to the world reaches."""
    world.update_geometry(world.initial_configuration())
    front = 0.0
    for index, geometry in enumerate(world.collision_model.geometryObjects):
        if geometry.parentJoint != 0 or not geometry.name.startswith(f"{robot}/"):
            continue
        geometry.geometry.computeLocalAABB()
        box = geometry.geometry.aabb_local
        placement = world.collision_data.oMg[index]
        front = max(front, *(float(placement.act(c)[0]) for c in _corners(box.min_, box.max_)))
    return front


def _ready_configuration(world: World, robot: str, target: np.ndarray) -> np.ndarray | None:
    """A collision-free q with the gripper at ``target`` pointing down (module docstring, 3).

    Seeds vary the joints of the chain that carries the gripper (the others keep the
    middle of their range). Of the solutions, those whose arm joints (a range of a radian or
    more: not fingers) keep :data:`LIMIT_MARGIN` of their range from the limits; of
    those, the closest to the middle of the joint ranges.
    """
    rng = np.random.default_rng(0)
    base = _middle_configuration(world)
    joints = _chain_q(world, f"{robot}/gripper")
    lower = world.model.lowerPositionLimit[joints]
    upper = world.model.upperPositionLimit[joints]
    bounded = np.isfinite(lower) & np.isfinite(upper)
    low, high = np.where(bounded, lower, -np.pi), np.where(bounded, upper, np.pi)
    arm = high - low >= 1.0
    best, best_distance = None, np.inf
    for attempt in range(READY_SEEDS):
        seed = base.copy()
        if attempt:
            seed[joints] = rng.uniform(low, high)
        q = _point_down(world, f"{robot}/gripper", target, seed)
        if q is None or not world.is_collision_free(q):
            continue
        margin = np.minimum(q[joints] - low, high - q[joints]) / (high - low)
        distance = float(np.linalg.norm(q[joints] - base[joints]))
        if np.all(margin[arm] >= LIMIT_MARGIN) and distance < best_distance:
            best, best_distance = q, distance
    return best


def _middle_configuration(world: World) -> np.ndarray:
    """The initial configuration with every bounded robot joint at the middle of its range."""
    q = world.initial_configuration()
    for indices in world.robot_q.values():
        for i in indices:
            low, high = world.model.lowerPositionLimit[i], world.model.upperPositionLimit[i]
            if np.isfinite(low) and np.isfinite(high) and i not in world.locked_q:
                q[i] = (low + high) / 2
    return q


def _chain_q(world: World, frame: str) -> np.ndarray:
    """q indices of the unlocked 1-DoF joints from the root to ``frame``."""
    model = world.model
    joint = model.frames[model.getFrameId(frame)].parentJoint
    indices = []
    while joint != 0:
        if model.nqs[joint] == 1 and model.idx_qs[joint] not in world.locked_q:
            indices.append(model.idx_qs[joint])
        joint = model.parents[joint]
    return np.array(indices[::-1], dtype=int)


def _point_down(world: World, gripper_frame: str, target: np.ndarray, q: np.ndarray):
    """Gripper at ``target`` with its z axis down, from ``q``; ``None`` if not converged.

    Damped least squares on the residual, and in its null space a pull of the joints
    towards the middle of their ranges for the first half of the iterations, so that of
    the many solutions of a redundant arm one far from its limits is found; the second
    half solves the task alone (the pull leaks into it through the damping).
    """
    model, data = world.model, world.model.createData()
    frame_id = model.getFrameId(gripper_frame)
    active = np.flatnonzero(world.active_v)
    middle = _middle_configuration(world)
    down = np.array([0.0, 0.0, -1.0])
    for iteration in range(IK_ITERATIONS):
        gain = POSTURE_GAIN if iteration < IK_ITERATIONS // 2 else 0.0  # then polish the task
        pin.framesForwardKinematics(model, data, q)
        pose = data.oMf[frame_id]
        z_axis = pose.rotation[:, 2]
        residual = np.concatenate([pose.translation - target, z_axis - down])
        jacobian = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)
        stacked = np.vstack([jacobian[:3], -pin.skew(z_axis) @ jacobian[3:]])[:, active]
        pseudo_inverse = stacked.T @ np.linalg.inv(stacked @ stacked.T + IK_DAMPING * np.eye(6))
        null_space = np.eye(len(active)) - pseudo_inverse @ stacked
        posture = null_space @ (gain * pin.difference(model, q, middle)[active])
        if np.linalg.norm(residual) < IK_TOLERANCE and np.linalg.norm(posture) < IK_TOLERANCE:
            return q
        step = np.zeros(model.nv)
        step[active] = -pseudo_inverse @ residual + posture
        q = pin.integrate(model, q, step)
        q[world.limited] = np.clip(q[world.limited], model.lowerPositionLimit[world.limited],
                                   model.upperPositionLimit[world.limited])
    return None
