"""Joining the plan after a servoed segment: the posture starts where the arm stands and joins the plan.

A grasp servoed on a slipped object (the box flip's hand change, near a singular wrist) can end
with a joint 0.5-0.7 rad off the plan; the next segment's entry check counts that offset as
intended (the supervisor's ``servo_offset``) and its posture references join the plan by the
segment's end (``joined``) instead of snapping back at the posture gain, object in hand.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from taskc.control.bundle import PostureTask, RelativePoseTask, SegmentData
from taskc.run.control import Join, SegmentController, build_robots, join_stretch, joined

RATE = 500.0


def _data(duration_s: float) -> SegmentData:
    t = np.arange(0.0, duration_s + 1e-12, 1.0 / RATE)
    s = t / t[-1]
    posture = np.column_stack([s, -s, 0.5 * s])
    return SegmentData({"t": t, "q": posture.copy(), "posture__r": posture})


POSTURE = SimpleNamespace(robots=["r"], reference=SimpleNamespace(keys={"r": "posture__r"},
                                                                  joints={"r": ["j1", "j2", "j3"]}))


def test_joined_posture_starts_at_the_offset_and_ends_on_the_plan_at_rest():
    data = _data(0.4)
    out = joined(data, [POSTURE, POSTURE], {"r": {"j1": 0.6, "j3": -0.2}})  # one key, two tasks: once
    shift = out.array("posture__r") - data.array("posture__r")
    np.testing.assert_allclose(shift[0], [0.6, 0.0, -0.2], atol=1e-12)
    np.testing.assert_allclose(shift[-1], 0.0, atol=1e-12)
    speed = np.diff(shift[:, 0]) * RATE
    assert abs(speed[0]) < 0.05 and abs(speed[-1]) < 0.05  # smoothstep: no jump at either end
    assert np.max(np.abs(speed)) == pytest.approx(1.5 * 0.6 / 0.4, rel=0.01)
    np.testing.assert_array_equal(out.q, data.q)  # the plan itself (entry check, tracking) is kept
    assert np.all(np.diff(shift[:, 0]) <= 1e-15)  # monotone: straight back to the plan


def test_join_stretch_slows_a_segment_whose_joining_would_be_too_fast():
    data = _data(0.4)
    speed = np.full(3, 1.0)
    assert join_stretch(data, None, 8) == 1
    assert join_stretch(data, Join(np.array([0.2, 0.0, 0.0]), speed), 8) == 1  # 0.75 rad/s
    assert join_stretch(data, Join(np.array([0.0, -0.6, 0.0]), speed), 8) == 3  # 2.25 rad/s against 1
    assert join_stretch(data, Join(np.array([5.0, 0.0, 0.0]), speed), 8) == 8  # at most max_stretch


def _kinematic_run(world, bundle, index: int, offset: np.ndarray, join: Join | None):
    """Segment ``index`` run kinematically (the joints reach each target) from the plan's start + ``offset``:
    the commanded joints at every tick, with real PlaCo stacks."""
    names = [f"panda/{j}" for j in world.robot_joint_names["panda"]]
    arm = tuple(j for j in names if "finger" not in j)
    controller = SegmentController(world, bundle, index, build_robots(bundle), arm, None, join)
    q = controller.reference(0).copy()
    rows = np.array([world.model.idx_qs[world.model.getJointId(j)] for j in arm])
    q[rows] += offset
    fingers = {j.split("/", 1)[1]: float(q[world.model.idx_qs[world.model.getJointId(j)]])
               for j in names if "finger" in j}
    encoders = {"panda": {**{j.split("/", 1)[1]: float(v) for j, v in zip(arm, q[rows], strict=True)}, **fingers}}
    controller.start(q, encoders)
    path = [q[rows].copy()]
    for k in range(controller.ticks - 1):
        targets = controller.targets(k, q, encoders)
        q[rows] = targets
        encoders["panda"].update({j.split("/", 1)[1]: float(v) for j, v in zip(arm, targets, strict=True)})
        path.append(targets.copy())
    posture = next(t for t in controller.segment.tasks if isinstance(t, PostureTask))
    columns = [posture.reference.joints["panda"].index(j.split("/", 1)[1]) for j in arm]
    plan = controller.plan.array(posture.reference.keys["panda"])[:, columns]  # interpolated when re-timed
    return np.array(path) - plan  # off the plan, tick by tick


def test_a_segment_joins_the_plan_from_an_offset_wrist_instead_of_snapping_back(pick_place_bundle):
    world, bundle = pick_place_bundle
    # the transfer after the lift: posture only (the cube follows the hand); a kinematic run moves no object
    index = next(s.index for s in bundle.segments if s.index > 0 and s.kind == "other"
                 and not any(isinstance(t, RelativePoseTask) for t in s.tasks))
    offset = np.zeros(7)
    offset[6] = 0.6  # the wrist turned 0.6 rad by the servoing before
    limit = world.model.velocityLimit[world.model.idx_vs[world.model.getJointId("panda/panda_joint7")]]
    speed = np.full(7, 0.5 * limit)
    dt = float(bundle.manifest.control.dt)

    snapped = _kinematic_run(world, bundle, index, offset, None)
    joining = _kinematic_run(world, bundle, index, offset, Join(offset, speed))
    wrist_speed = np.abs(np.diff(joining[:, 6])) / dt  # of the wrist against its plan
    # Without the join the posture pulls the wrist back from the first tick (gain 50/s: 30 rad/s
    # asked, about 1.4 rad/s done at its weight); joined, it starts at rest and stays within half
    # the velocity limit.
    assert np.abs(np.diff(snapped[:, 6]))[:5].max() / dt > 0.3 * limit
    assert wrist_speed.max() <= 0.5 * limit * 1.05
    assert wrist_speed[:5].max() < 0.1 * limit
    assert abs(joining[-1, 6]) < 0.01  # back on the plan at the segment's end
    assert np.abs(joining[-1]).max() < 0.01
