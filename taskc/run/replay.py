"""Open-loop replay of a bundle in PlaCo alone: does the stack reproduce the plan?

Each robot is rebuilt in PlaCo from the bundle (:mod:`taskc.run.placo_stack`) and
put at the plan's first configuration. Then, segment after segment and tick after
tick at the control rate, the segment's stack is stepped with the plan's own
configuration as the measurement of everything outside the robot (object poses,
surfaces, other robots); the robot's joints are PlaCo's own integrated state (open
loop: nothing resets them to the plan). After every tick the PlaCo robot's gripper
frames, and the frames of the objects it holds (through the grasp measured at segment
start), are compared with the plan's.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from taskc.control.bundle import Bundle
from taskc.errors import CompileError
from taskc.run.placo_stack import SegmentStack, build_placo_robot
from taskc.world import World


@dataclass
class ReplayReport:
    """Worst position (m) and orientation (rad) error per frame, over the whole bundle and per segment."""

    position_error: dict[str, float] = field(default_factory=dict)
    orientation_error: dict[str, float] = field(default_factory=dict)
    per_segment: list[dict] = field(default_factory=list)
    ticks: int = 0
    time_s: float = 0.0
    min_scale: float = 1.0

    @property
    def max_position_error(self) -> float:
        return max(self.position_error.values(), default=0.0)

    def to_dict(self) -> dict:
        return {"max_position_error_m": self.max_position_error,
                "position_error_m": self.position_error, "orientation_error_rad": self.orientation_error,
                "per_segment": self.per_segment, "ticks": self.ticks, "time_s": self.time_s,
                "min_scale": self.min_scale}


def world_pose_function(world: World):
    """``pose(name, q)``: world pose of an object, surface or gripper frame in the world model at ``q``."""
    cache: dict = {"q": None}

    def pose(name: str, q: np.ndarray) -> pin.SE3:
        if cache["q"] is None or not np.array_equal(cache["q"], q):
            world.forward(q)
            cache["q"] = q.copy()
        return pin.SE3(world.data.oMf[world.frame_id(name)])

    return pose


def _rotation_error(a: pin.SE3, b: pin.SE3) -> float:
    return float(np.linalg.norm(pin.log3(a.rotation.T @ b.rotation)))


def replay_bundle(bundle: Bundle, world: World) -> ReplayReport:
    """Replay ``bundle`` open loop in PlaCo; ``world`` (from the spec) provides the plan's frame poses."""
    if world.planar_bases:  # PlaCo would need the base as its floating root (issue 11)
        raise CompileError(f"robot(s) {', '.join(world.planar_bases)} have a planar (mobile) base: the bundle is "
                           "complete, but the PlaCo replay drives fixed-base and legged robots only; compile "
                           "without --replay")
    started = time.perf_counter()
    manifest = bundle.manifest
    robots = {r.name: build_placo_robot(manifest, r.name) for r in manifest.robots}
    pose = world_pose_function(world)
    report = ReplayReport()
    first = bundle.segment_data(0).q[0]
    for name, robot in robots.items():
        robot.set_joints(dict(zip(robot.joints, first[world.robot_q[name]], strict=False)))

    def record(errors_p, errors_r, frame, a, b):
        errors_p[frame] = max(errors_p.get(frame, 0.0), float(np.linalg.norm(a.translation - b.translation)))
        errors_r[frame] = max(errors_r.get(frame, 0.0), _rotation_error(a, b))

    for index, segment in enumerate(bundle.segments):
        data = bundle.segment_data(index)
        qs = data.q
        stacks = {}
        for name, robot in robots.items():
            # Masked finger joints follow the plan (the gripper actions of a real run).
            robot.set_joints({j: qs[0][world.joint_q_index(name, j)] for j in robot.finger_joints})
            stacks[name] = SegmentStack(robot, segment, data, manifest)
            stacks[name].start(qs[0], pose)
        held = set(segment.roles.held_at_start) & set(segment.roles.held_at_end)
        grasps = {}
        for gripper, handle in held:
            obj = world.handles[handle].object
            grasps[(gripper, obj)] = pose(gripper, qs[0]).actInv(pose(obj, qs[0]))
        seg_p: dict[str, float] = {}
        seg_r: dict[str, float] = {}
        for k in range(len(qs) - 1):
            for stack in stacks.values():
                stack.step(k, qs[k], pose)
                if stack.has_scaled:
                    report.min_scale = min(report.min_scale, float(stack.solver.scale))
            target = qs[k + 1]
            for robot in robots.values():
                for gripper in robot.gripper_links:
                    actual = robot.world_pose(gripper)
                    record(seg_p, seg_r, gripper, actual, pose(gripper, target))
                    for (g, obj), T_g_o in grasps.items():
                        if g == gripper:
                            record(seg_p, seg_r, obj, actual * T_g_o, pose(obj, target))
            report.ticks += 1
        for frame, value in seg_p.items():
            report.position_error[frame] = max(report.position_error.get(frame, 0.0), value)
            report.orientation_error[frame] = max(report.orientation_error.get(frame, 0.0), seg_r[frame])
        report.per_segment.append({"index": segment.index, "transition": segment.transition,
                                   "kind": segment.kind, "position_error_m": seg_p,
                                   "orientation_error_rad": seg_r})
    report.time_s = time.perf_counter() - started
    return report
