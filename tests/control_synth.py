"""A hand-made pick-and-place trajectory on the real World (IK waypoints + smooth joint interpolation).

Used only where the tests need a plan-shaped artifact independent of the planner
(visibility cases, bundle corruption); the evidence tests use real plans.
It returns a :class:`taskc.plan.artifact.Plan` (format taskc-plan v1) stamped with the
world's spec file and hash, made without a graph (``graph_hash`` empty: compile it with
``world=``, never with a graph).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from taskc.plan.artifact import Junction, Plan, PlanSegment, PlanStats, SpecReference, file_sha256
from taskc.world import World
from taskc.world.world import v_names


def robot_velocity_indices(world: World, robot: str) -> np.ndarray:
    """Indices in v of ``robot``'s joints that are not locked."""
    model = world.model
    joints = [j for j in range(1, model.njoints) if model.names[j].startswith(f"{robot}/")]
    indices = np.array([model.idx_vs[j] + k for j in joints for k in range(model.nvs[j])], dtype=int)
    return indices[world.active_v[indices]]


def ik(world: World, q0: np.ndarray, frame: str, target: pin.SE3, iterations: int = 200,
       robot: str | None = None) -> np.ndarray:
    """Damped least squares on the joints of ``robot`` (default: the first) to put ``frame`` at ``target``."""
    model, data = world.model, world.data
    frame_id = model.getFrameId(frame)
    q = q0.copy()
    active = robot_velocity_indices(world, robot or world.spec.robots[0].name)
    for _ in range(iterations):
        pin.framesForwardKinematics(model, data, q)
        error = pin.log6(data.oMf[frame_id].actInv(target)).vector
        if np.linalg.norm(error) < 1e-10:
            break
        pin.computeJointJacobians(model, data, q)
        jacobian = pin.getFrameJacobian(model, data, frame_id, pin.LOCAL)[:, active]
        step = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + 1e-6 * np.eye(6), error)
        dv = np.zeros(model.nv)
        dv[active] = step
        q = pin.integrate(model, q, dv)
    return world.clamp(q)


def _smooth(alpha):
    return alpha ** 3 * (10 - 15 * alpha + 6 * alpha ** 2)


def synthetic_plan(world: World, handle: str = "cube/top_x", gripper: str = "panda/gripper",
                   goal_shift=(0.0, 0.30, 0.0), dt: float = 0.01, lift: float = 0.05) -> Plan:
    """Transit, grasp, lift, transfer, put, release, as a taskc-plan v1 :class:`Plan`."""
    q_init = world.initial_configuration()
    obj = world.handles[handle].object
    T_obj_A = world.object_pose(q_init, obj)
    T_obj_handle = T_obj_A.actInv(world.frame_pose(q_init, handle))
    info = world.handles[handle]
    clearance = world.grippers[gripper].clearance + info.clearance
    pregrasp = pin.SE3(np.eye(3), -clearance * info.approach_axis)
    T_obj_B = pin.SE3(T_obj_A.rotation, T_obj_A.translation + np.array(goal_shift))
    up = pin.SE3(np.eye(3), np.array([0, 0, lift]))

    def gripper_at(T_obj, offset):
        return T_obj * T_obj_handle * offset

    seed = q_init.copy()
    q_pre_A = ik(world, seed, gripper, gripper_at(T_obj_A, pregrasp))
    q_grasp_A = ik(world, q_pre_A, gripper, gripper_at(T_obj_A, pin.SE3.Identity()))
    q_lift_A = ik(world, q_grasp_A, gripper, up * gripper_at(T_obj_A, pin.SE3.Identity()))
    q_lift_B = ik(world, q_lift_A, gripper, up * gripper_at(T_obj_B, pin.SE3.Identity()))
    q_grasp_B = ik(world, q_lift_B, gripper, gripper_at(T_obj_B, pin.SE3.Identity()))
    q_pre_B = ik(world, q_grasp_B, gripper, gripper_at(T_obj_B, pregrasp))
    g, h = gripper, handle
    grasped = f"{g} grasps {h}"
    pre, inter, place = (f"{g} > {h} | f_pregrasp", f"{g} > {h} | f_intersec", f"{g} > {h} | f_preplace")
    # (transition, kind, source, target, containing state, start, end, object held?, duration s)
    legs = [
        (f"{g} > {h} | f_01", "other", "free", pre, "free", q_init, q_pre_A, None, 1.5),
        (f"{g} > {h} | f_12", "grasp", pre, inter, "free", q_pre_A, q_grasp_A, None, 1.0),
        (f"{g} > {h} | f_23", "lift", inter, place, grasped, q_grasp_A, q_lift_A, "held", 0.8),
        ("Loop | 0-0", "loop", grasped, grasped, grasped, q_lift_A, q_lift_B, "held", 1.5),
        (f"{g} < {h} | 0-0_32", "put", place, inter, grasped, q_lift_B, q_grasp_B, "held", 0.8),
        (f"{g} < {h} | 0-0_21", "release", inter, pre, "free", q_grasp_B, q_pre_B, None, 1.0),
    ]
    segments, junctions = [], []
    t = 0.0
    T_grasp = None
    for name, kind, source, target, containing, qa, qb, held, duration in legs:
        count = round(duration / dt)
        times = t + np.arange(count + 1) * dt
        rows, vels = [], []
        qa = qa.copy()
        if segments:  # objects where the previous segment left them
            world.set_object_pose(qa, obj, world.object_pose(segments[-1].q[-1], obj))
        if held == "held":
            T_grasp = world.frame_pose(qa, gripper).actInv(world.object_pose(qa, obj))
        placed = world.object_pose(qa, obj)
        for k in range(count + 1):
            alpha = k / count
            s = _smooth(alpha)
            q = pin.interpolate(world.model, qa, qb, s)
            if held == "held":
                world.set_object_pose(q, obj, world.frame_pose(q, gripper) * T_grasp)
            else:
                world.set_object_pose(q, obj, placed)
            rows.append(q)
        rows = np.array(rows)
        for k in range(count + 1):
            a, b = max(k - 1, 0), min(k + 1, count)
            vels.append(pin.difference(world.model, rows[a], rows[b]) / ((b - a) * dt))
        if not junctions:
            junctions.append(Junction(t=t, state=source, q=rows[0]))
        segments.append(PlanSegment(
            index=len(segments), transition=name, kind=kind, source_state=source, target_state=target,
            containing_state=containing, t_start=float(times[0]), t_end=float(times[-1]),
            duration_s=float(duration), pieces=[(0, count)], times=times, q=rows, v=np.array(vels)))
        junctions.append(Junction(t=float(times[-1]), state=target, q=rows[-1]))
        t = float(times[-1])
    stats = PlanStats(iterations=0, nodes=0, connections_tried=0, connections_made=0, projections=0,
                      collision_checks=0, reached_states=[], transitions={})
    return Plan(spec=SpecReference(path=str(world.spec_path), sha256=file_sha256(world.spec_path)),
                graph_hash="", seed=0, q_names=list(world.q_names), v_names=v_names(world.model),
                settings=world.spec.planner.model_dump(), segments=segments, junctions=junctions,
                stats=stats)


def for_world(plan: Plan, world: World) -> Plan:
    """``plan`` stamped as made on ``world``'s spec (one trajectory compiled on variants of a spec)."""
    reference = SpecReference(path=str(world.spec_path), sha256=file_sha256(world.spec_path))
    return plan.model_copy(update={"spec": reference})
