"""Loop with an object held by two grippers (paper IV-B f): one gripper's pose in the other.

Built on the REAL dual-arm plan (``specs/dual_panda_box_flip.yaml``, seed 0): at the
handover junction both grippers hold the box. The planner does not need to move inside
that state, so a loop segment is made there from real configurations of the graph: the
left arm is pushed along a smooth out-and-back joint motion and every sample is projected
by the graph's :class:`~taskc.graph.Projector` onto the loop transition of the two-grasp
state (both grasps kept, so both arms and the box move). The segment is inserted into the
plan between the grasp that creates the double grasp and the release that ends it, then
the whole plan is compiled on the planner's own graph.

Checked: the loop's stack holds the gripper-in-gripper task (level 2, encoders, reference
frozen at segment start, vision refused with its reason), segments without a double grasp
omit it, the bundle replays open loop within 1 mm on every gripper and on the box, and the
task does its job: when the other arm strays from the plan, the stack keeps the frozen
relative pose (the posture task alone would not).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from taskc.plan.artifact import Plan

DUAL = "dual_panda_box_flip"
LOOP_SAMPLES = 41  # per half of the out-and-back motion
LOOP_DURATION = 2.0  # s


def _double_grasp_junction(world, graph, plan):
    """(index of the segment ending in a state where two grippers hold one object, that state)."""
    for index, segment in enumerate(plan.segments):
        state = graph.states[segment.target_state]
        objects = [world.handles[h].object for _, h in state.grasps]
        if not state.is_waypoint and len(objects) != len(set(objects)):
            return index, state
    pytest.fail(f"the {DUAL} plan has no junction where one object is held by two grippers")


def _loop_path(world, graph, state, q0):
    """Configurations of an out-and-back loop in ``state`` from ``q0``, each projected on its leaf."""
    from taskc.graph import Projector

    loop = next(t for t in graph.transitions.values() if t.kind == "loop" and t.source == state.name)
    constraints = loop.constraints_with_rhs(loop.leaf_of(q0))
    projector = Projector(world, threshold=graph.threshold)
    left = world.robot_q["left"]
    delta = np.zeros(len(left))
    # Shoulder and wrist out of the handover pose (there joint 2 is near 0, so joints 1 and 3 are
    # aligned, and joint 6 is at its upper limit), elbow and shoulder yaw: rad.
    delta[:6] = 0.2, -0.5, 0.0, 0.2, 0.0, -0.4
    out, q = [], np.array(q0, dtype=float)
    for i in range(LOOP_SAMPLES):
        s = np.sin(0.5 * np.pi * i / (LOOP_SAMPLES - 1)) ** 2  # 0 -> 1, zero velocity at both ends
        candidate = q.copy()
        candidate[left] = q0[left] + s * delta
        result = projector.project(candidate, constraints)
        assert result.success, f"sample {i}: projection residual {result.residual:.2e}"
        q = result.q
        out.append(q)
    path = np.array(out + out[-2::-1])  # back along the same configurations: ends exactly at q0
    return loop, path


def _loop_segment(graph, state, q0, t0):
    """(path, the plan segment of the loop as a dict) for a loop in ``state`` from ``q0`` at time ``t0``."""
    world = graph.world
    loop, path = _loop_path(world, graph, state, q0)
    times = t0 + np.linspace(0.0, LOOP_DURATION, len(path))
    last = len(path) - 1
    # Central differences (one-sided at the ends), in the tangent layout of v.
    velocities = [pin.difference(world.model, path[max(k - 1, 0)], path[min(k + 1, last)])
                  / (times[min(k + 1, last)] - times[max(k - 1, 0)]) for k in range(len(path))]
    return path, {"index": 0, "transition": loop.name, "kind": "loop", "source_state": state.name,
                  "target_state": state.name, "containing_state": loop.containing_state,
                  "t_start": t0, "t_end": t0 + LOOP_DURATION, "duration_s": LOOP_DURATION,
                  "pieces": [(0, last)], "times": times.tolist(), "q": path.tolist(),
                  "v": np.array(velocities).tolist()}


def _with_loop(plan: Plan, index: int, segment: dict) -> Plan:
    """``plan`` with ``segment`` inserted before its segment ``index``, every later segment and junction
    delayed by its duration, the loop's end junction added, the segments renumbered (dump, edit, validate)."""
    document = plan.model_dump()
    shift = segment["duration_s"]
    for later in document["segments"][index:]:
        later["t_start"] += shift
        later["t_end"] += shift
        later["times"] = [t + shift for t in later["times"]]
    # junctions[k + 1] is where segment k ends; the loop starts at junctions[index] and ends where it started.
    for later in document["junctions"][index + 1:]:
        later["t"] += shift
    document["junctions"].insert(index + 1, {"t": segment["t_end"], "state": segment["target_state"],
                                             "q": segment["q"][-1]})
    document["segments"].insert(index, segment)
    for k, entry in enumerate(document["segments"]):
        entry["index"] = k
    return Plan.model_validate(document)


@pytest.fixture(scope="module")
def double_grasp(real_plans):
    """The real plan with two loops inserted: a transfer (box in the left gripper) and the double grasp."""
    from taskc.control import compile_bundle

    if real_plans.get(DUAL) is None:
        pytest.fail(f"the planner found no plan for {DUAL} with seed 0")
    world, graph, plan = real_plans[DUAL]
    index, state = _double_grasp_junction(world, graph, plan)
    after = plan.segments[index + 1]
    path, segment = _loop_segment(graph, state, after.q[0], after.t_start)
    edited = _with_loop(plan, index + 1, segment)
    # A loop where one gripper alone holds the box: the gripper-in-gripper task must be omitted there.
    single = next(i for i, s in enumerate(edited.segments)
                  if len(graph.states[s.source_state].grasps) == 1 and not graph.states[s.source_state].is_waypoint)
    first = edited.segments[single]
    _, transfer = _loop_segment(graph, graph.states[first.source_state], first.q[0], first.t_start)
    edited = _with_loop(edited, single, transfer)
    loop_index = index + 2 if single <= index + 1 else index + 1
    loop = edited.segments[loop_index]
    assert (loop.kind, loop.source_state) == ("loop", state.name) and np.array_equal(loop.q, path)
    bundle = compile_bundle(edited, graph, world=world)
    return world, graph, state, path, bundle, loop_index


def test_loop_path_is_real(double_grasp):
    world, graph, state, path, _, _ = double_grasp
    assert max(state.residual(q) for q in path) < graph.threshold
    assert all(world.is_collision_free(q) for q in path)
    box = world.objects["box"].q_slice
    assert np.ptp(path[:, box][:, :3], axis=0).max() > 0.05, "the box hardly moved: a loop of nothing"

    def right_in_left(q):
        world.forward(q)
        return world.data.oMf[world.grippers["left/gripper"].frame_id].actInv(
            world.data.oMf[world.grippers["right/gripper"].frame_id])

    start = right_in_left(path[0])
    for q in path:  # the two grippers keep their relative pose (both hold the box)
        assert np.linalg.norm(pin.log6(start.actInv(right_in_left(q))).vector) < 1e-3


def test_stack_holds_one_gripper_in_the_other(double_grasp):
    _, _, state, _, bundle, loop_index = double_grasp
    segment = bundle.segments[loop_index]
    assert segment.kind == "loop" and segment.source_state == state.name
    assert segment.roles.source == "graph" and segment.roles.second_gripper is not None
    relative = [t for t in segment.tasks if t.type == "relative_pose"]
    assert [t.relation for t in relative] == ["gripper_in_gripper"], segment.tasks
    task = relative[0]
    assert (task.level, task.priority) == (2, "scaled")
    assert {task.frame_a.name, task.frame_b.name} == {"left/gripper", "right/gripper"}
    assert task.frame_a.kind == "measured" and task.frame_b.kind == "robot"  # two robots
    assert task.robot == task.frame_b.name.split("/")[0]
    assert task.measurement == "kinematics"
    assert task.reference.kind == "frozen_at_start"
    assert "joint encoders" in task.measured_inputs
    assert not task.visual_servoing.used and "visual feature" in task.visual_servoing.reason
    levels = [t.level for t in segment.tasks]
    assert levels == sorted(levels) and levels[0] == 1 and levels[-1] == 3
    assert segment.omitted_tasks == []
    assert segment.gripper_actions.at_start == [] and segment.gripper_actions.at_end == []  # both keep holding
    others = [s for s in bundle.segments if s.kind == "loop" and s.index != loop_index]
    assert others, "the transfer loop is missing"
    for other in others:  # one gripper holds the box: no gripper-in-gripper task
        assert not [t for t in other.tasks if t.type == "relative_pose"]
        assert [o.name for o in other.omitted_tasks] == ["relative_pose:gripper_in_gripper"]
        assert "two grippers" in other.omitted_tasks[0].reason


def test_replay_within_one_millimetre(double_grasp, tmp_path):
    from taskc.control import load_bundle, write_bundle
    from taskc.run.replay import replay_bundle

    world, _, _, _, bundle, loop_index = double_grasp
    report = replay_bundle(load_bundle(write_bundle(bundle, tmp_path / "bundle")), world)
    loop = report.per_segment[loop_index]
    assert loop["kind"] == "loop"
    assert {"left/gripper", "right/gripper", "box"} <= set(loop["position_error_m"])
    for frame, error in report.position_error.items():
        assert error < 1e-3, f"{frame} off by {error * 1e3:.3f} mm"
    assert report.min_scale > 0.5


def _stray(k: int, count: int) -> float:
    """0 outside the middle half of the segment, a smooth bump up to 1 inside it."""
    x = (k - count / 4) / (count / 2)
    return float(np.sin(np.pi * x) ** 2) if 0.0 <= x <= 1.0 else 0.0


@pytest.mark.parametrize("with_task", [True, False], ids=["gripper_in_gripper", "posture_only"])
def test_frozen_relative_pose_follows_a_straying_arm(double_grasp, with_task):
    """The other arm is measured up to 0.05 rad off its plan on its shoulder: the leading stack follows it.

    The stray is applied in the middle half of the segment, where the leading arm is away from the
    singular, joint-limited handover pose the plan reaches (there no controller could follow).
    """
    from taskc.run.placo_stack import SegmentStack, build_placo_robot
    from taskc.run.replay import world_pose_function

    world, _, _, _, bundle, loop_index = double_grasp
    manifest, segment = bundle.manifest, bundle.segments[loop_index]
    data = bundle.segment_data(loop_index)
    task = next(t for t in segment.tasks if t.type == "relative_pose")
    if not with_task:
        segment = segment.model_copy(update={"tasks": [t for t in segment.tasks if t.type != "relative_pose"]})
    leader = task.robot
    robot = build_placo_robot(manifest, leader)
    qs = data.q
    robot.set_joints(dict(zip(robot.joints, qs[0][world.robot_q[leader]], strict=False)))
    pose = world_pose_function(world)
    stack = SegmentStack(robot, segment, data, manifest)
    stack.start(qs[0], pose)
    a, b = task.frame_a.name, task.frame_b.name
    frozen = pose(a, qs[0]).actInv(pose(b, qs[0]))
    stray = world.robot_q[world.grippers[a].robot][1]  # shoulder pitch of the other arm
    worst = displaced = 0.0
    for k in range(len(qs) - 1):
        measured = qs[k].copy()
        measured[stray] += 0.05 * _stray(k, len(qs))
        stack.step(k, measured, pose)
        target = qs[k + 1].copy()
        target[stray] += 0.05 * _stray(k + 1, len(qs))
        relative = pose(a, target).actInv(robot.world_pose(b))
        worst = max(worst, float(np.linalg.norm(frozen.actInv(relative).translation)))
        displaced = max(displaced, float(np.linalg.norm(pose(a, target).translation - pose(a, qs[k + 1]).translation)))
    assert displaced > 0.02  # the other gripper really strays (some centimetres)
    if with_task:
        assert worst < 1e-3, f"gripper-in-gripper pose drifted by {worst * 1e3:.2f} mm"
    else:
        assert worst > 1e-2, "without the task the straying arm should open the grasp (test would be vacuous)"
