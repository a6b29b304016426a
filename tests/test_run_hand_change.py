"""The box flip's hand-change grasp near a singular arm, in the real PlaCo stack (kinematic loop).

The fixture ``tests/data/box_flip_hand_change`` is segment 4 of campaign trial 2's bundle (a bundle
cut down to that segment): the right hand grasps the box the left hand holds, the right elbow
planned 2.8 mm from its stretched (singular) reach. The loop is kinematic: each tick the robots are
set to the joints PlaCo commanded, and the measured box is where the left gripper carries it at
the measured grasp. A box a centimetre and a half beyond the right arm's reach made the scaled
relative task run the arm at its velocity limits along the weak direction (the step ``(u·b)/σ``
with σ ~ 0.02): 0.8 rad off the plan, the hand 63 mm off. With the damped step
(``taskc.run.placo_stack``, Singularities) the right hand stays within its reach (9.8 mm off), and
with the left arm carrying the box the rest of the way (``SegmentController._hand_change``) the
grasp closes (0.9 mm) with both arms within 0.1 rad of the plan.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pybullet_data
import pytest

from taskc.control.bundle import load_bundle
from taskc.run.control import SegmentController, build_robots
from taskc.world import build_world

FIXTURE = Path(__file__).parent / "data" / "box_flip_hand_change"
SPEC = Path(__file__).resolve().parent.parent / "specs" / "dual_panda_box_flip.yaml"
HOLD_TICKS = 250  # 0.5 s holding the last reference after the segment's 114 ticks


@pytest.fixture(scope="module")
def hand_change(tmp_path_factory):
    """The cut-down bundle (its robots' URDF is this interpreter's pybullet_data Panda) and the world."""
    directory = tmp_path_factory.mktemp("hand_change") / "bundle"
    shutil.copytree(FIXTURE, directory)
    manifest = json.loads((directory / "manifest.json").read_text())
    for robot in manifest["robots"]:
        robot["urdf"] = str(Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf")
    (directory / "manifest.json").write_text(json.dumps(manifest))
    return load_bundle(directory), build_world(SPEC)


def run_hand_change(bundle, world, offset: np.ndarray) -> tuple[float, float]:
    """The segment from its planned start with the box ``offset`` (world, m) off its plan, carried by the
    left gripper; returns the right hand's final error to its reference (m) and the largest joint
    excursion from the plan (rad)."""
    robots = build_robots(bundle)
    names = list(world.q_names)
    commanded = tuple(f"{robot}/{joint}" for robot in robots for joint in robots[robot].joints)
    controller = SegmentController(world, bundle, 0, robots, commanded)
    q = controller.reference(0).copy()
    box = world.object_pose(q, "box")
    world.set_object_pose(q, "box", pin.SE3(box.rotation, box.translation + offset))
    grasp = world.frame_pose(q, "left/gripper").actInv(world.object_pose(q, "box"))
    encoders = {r: {j: float(q[names.index(f"{r}/{j}")]) for j in robots[r].joints} for r in robots}
    controller.start(q, encoders)
    excursion = 0.0
    for k in range(controller.ticks - 1 + HOLD_TICKS):
        targets = controller.targets(k, q, encoders)
        for (robot, joint), value in zip(controller.command_map, targets, strict=True):
            encoders[robot][joint] = float(value)
            q[names.index(f"{robot}/{joint}")] = float(value)
        world.set_object_pose(q, "box", world.frame_pose(q, "left/gripper") * grasp)
        plan = controller.reference(k + 1)
        excursion = max(excursion, max(abs(q[names.index(c)] - plan[names.index(c)]) for c in commanded
                                       if "finger" not in c))
    stack = controller.stacks["right"]
    relative = stack.relative[0]
    now = pin.SE3(stack.robot.wrapper.get_T_a_b(relative.frame_a, relative.frame_b))
    error = pin.log6(now.actInv(pin.XYZQUATToSE3(relative.reference[-1]))).vector
    return float(np.linalg.norm(error[:3])), excursion


@pytest.mark.parametrize("offset", [0.015, 0.03])
def test_box_beyond_reach_is_brought_to_the_hand(hand_change, offset):
    """Along +x (away from the right shoulder, beyond its 2.8 mm of reach): before, the hand ended 62.6 mm
    off with 15 mm, the joints 0.81 rad off the plan; now 0.9 mm, 0.03 rad (30 mm: 0.9 mm, 0.06 rad)."""
    bundle, world = hand_change
    error, excursion = run_hand_change(bundle, world, np.array([offset, 0.0, 0.0]))
    assert error < 0.002
    assert excursion < 0.1


def test_box_within_reach_is_grasped(hand_change):
    """15 mm along -x (towards the right shoulder): the elbow bends and the hand reaches the box (0.85 mm:
    the reference's last sample against a box predicted one tick ahead)."""
    bundle, world = hand_change
    error, _ = run_hand_change(bundle, world, np.array([-0.015, 0.0, 0.0]))
    assert error < 0.002
