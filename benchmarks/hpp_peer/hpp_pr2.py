"""HPP's ``pr2-manipulation-two-hand`` in HPP 9.0.2: solve one seed (``hpp_suite.py``'s protocol).

Runs INSIDE the HPP virtualenv like ``hpp_suite.py`` (whose Scene, ``_finish``, ``solve`` and
``main`` it uses); ``suite.run_hpp_suite("pr2_two_hand", seeds)`` starts it once per seed::

    benchmarks/hpp_peer/hpp_env.sh benchmarks/hpp_peer/.venv-hpp/bin/python \
        benchmarks/hpp_peer/hpp_pr2.py pr2_two_hand 3

Written from HPP's script (hpp_benchmark, ``future/pr2-manipulation-two-hand/script.py``) with
pyhpp's API: PR2 from example-robot-data on a planar root, locked at (-3.2, -4, yaw 0) like its
fingers (0.5), head, torso (0.2) and laser (the fingers' mimic joints at 0: ``_locks``);
hpp_tutorial's kitchen; the box of the benchmark's
time (``specs/hpp_benchmark/assets/pr2_box.*``: hpp_tutorial 9.0.2's box lacks ``handle2``),
which taskc's spec ``specs/hpp_benchmark/pr2_two_hand.yaml`` loads too. Either gripper may
take either handle (the script's single rule allows every grasp); error threshold 1e-3, 40
projection iterations, Progressive path projector 0.2, Dichotomy path validation, collision
as the only configuration validation, 5000 planner iterations.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
from hpp_suite import ERD, IDENTITY, SCENES, Scene, _finish, main
from pyhpp.constraints import LockedJoint
from pyhpp.manipulation import Device, Graph, Problem, urdf
from pyhpp.manipulation.constraint_graph_factory import ConstraintGraphFactory

ASSETS = Path(__file__).resolve().parents[2] / "taskc" / "data" / "specs" / "hpp_benchmark" / "assets"
BASE = [-3.2, -4.0, 1.0, 0.0]  # the planar root's x, y, cos, sin (lockPlanarJoint)
UNIT = [-1.0001, 1.0001]  # bounds of a unit complex number's or quaternion's coordinates


def _locks() -> dict[str, list[float]]:
    """The script's locked joints and their values (q_init's), and the fingers' mimic joints at 0.

    PR2's URDF makes the finger tips and parallel roots mimic joints, which pinocchio (HPP's
    and ours) loads as independent joints: the script leaves them free, the planner sampling
    them like arm joints. taskc's spec holds them at 0, their value in the script's q_init, and
    so does this port: both planners solve the same problem (14 arm joints).
    """
    locks = {f"pr2/{side}_gripper_{finger}_finger_joint": [0.5] for side in "lr" for finger in "lr"}
    locks.update({f"pr2/{side}_gripper_{finger}_{part}_joint": [0.0]
                  for side in "lr" for finger in "lr" for part in ("finger_tip", "parallel_root")})
    locks.update({"pr2/head_pan_joint": [0.0], "pr2/head_tilt_joint": [0.0], "pr2/torso_lift_joint": [0.2],
                  "pr2/laser_tilt_mount_joint": [0.0], "pr2/root_joint": BASE})
    return locks


def build_pr2_two_hand() -> Scene:
    """PR2 moves the box 0.8 m along the kitchen's pancake table, turned over (module docstring)."""
    robot = Device("pr2-box")
    urdf.loadModel(robot, 0, "pr2", "planar", f"{ERD}/pr2_description/urdf/pr2.urdf",
                   f"{ERD}/pr2_description/srdf/pr2_manipulation.srdf", IDENTITY)
    urdf.loadModel(robot, 0, "box", "freeflyer", str(ASSETS / "pr2_box.urdf"), str(ASSETS / "pr2_box.srdf"),
                   IDENTITY)
    urdf.loadModel(robot, 0, "kitchen_area", "anchor", "package://hpp_tutorial/urdf/kitchen_area.urdf",
                   "package://hpp_tutorial/srdf/kitchen_area.srdf", IDENTITY)
    robot.setJointBounds("pr2/root_joint", [-5, -2, -5.2, -2.7] + UNIT * 2)
    robot.setJointBounds("box/root_joint", [-5.1, -2, -5.2, -2.7, 0, 1.5] + UNIT * 4)

    problem = Problem(robot)
    problem.clearConfigValidations()  # the script validates collisions only, not joint bounds
    problem.addConfigValidation("CollisionValidation")
    graph = Graph("graph", robot, problem)
    graph.errorThreshold(1e-3)
    graph.maxIterations(40)
    factory = ConstraintGraphFactory(graph)
    factory.setGrippers(["pr2/l_gripper", "pr2/r_gripper"])
    factory.environmentContacts(["kitchen_area/pancake_table_table_top"])
    factory.setObjects(["box"], [["box/handle", "box/handle2"]], [["box/box_surface"]])
    factory.generate()
    locks = _locks()
    locked = [LockedJoint(robot, joint, np.array(value)) for joint, value in locks.items()]
    graph.addNumericalConstraintsToGraph(locked)
    graph.initialize()

    model = robot.model()
    q_init = np.array(pin.neutral(model), dtype=float)  # getCurrentConfig: continuous joints at (1, 0)
    for joint, value in locks.items():
        rank = model.idx_qs[model.getJointId(joint)]
        q_init[rank:rank + len(value)] = value
    c = math.sqrt(2) / 2
    box = model.idx_qs[model.getJointId("box/root_joint")]
    q_goal = q_init.copy()
    q_init[box:box + 7] = [-2.5, -3.6, 0.76, 0, c, 0, c]
    q_goal[box:box + 7] = [-2.5, -4.4, 0.76, 0, -c, 0, c]
    return _finish(robot, problem, graph, q_init, q_goal, "pr2/", [locked], projector_step=0.2)


SCENES["pr2_two_hand"] = build_pr2_two_hand


if __name__ == "__main__":
    sys.exit(main())
