"""HPP's ``pyrene-on-the-ground`` in HPP 9.0.2 (pyhpp): solve one seed, print one JSON row.

Runs INSIDE the HPP virtualenv, one process per seed like :mod:`hpp_suite` (``suite.run_hpp_suite``
starts it)::

    benchmarks/hpp_peer/hpp_env.sh benchmarks/hpp_peer/.venv-hpp/bin/python \\
        benchmarks/hpp_peer/hpp_pyrene.py pyrene_on_the_ground 3

The model of HPP's script (hpp_benchmark, future/pyrene-on-the-ground/script.py), written with
pyhpp's core API (the script is a plain path-planning problem, no constraint graph):

* TALOS ``talos_full_v2`` (example-robot-data) on a free-flyer, the script's root bounds
  (x, y in [-3, 3], z in [0, 1]); the joint bounds are not validated, collisions are
  (``clearConfigValidations`` + ``CollisionValidation``).
* Sliding stability (``createSlidingStabilityConstraint`` with the ankles
  ``leg_left_6_joint`` / ``leg_right_6_joint`` and the partial CoM of the whole robot), every
  right-hand side from the half-sitting ``Q0``: the CoM in the left ankle's frame (3 rows), the
  right ankle in the left ankle's frame (6 rows), the left ankle's height, roll and pitch in the
  world (3 rows); every gripper joint and both torso joints locked at their Q0 values.
* Dichotomy path validation, Progressive path projector of step 0.2; ``Q1`` and ``Q2`` projected
  on the constraints, then HPP's default path planner (``DiffusingPlanner``, what
  ``ProblemSolver.solve`` runs) timed, 60 s budget. The script times ``solve()`` only (no path
  optimizer); ``optimize_time_s`` here is a RandomShortcut of 100 iterations, untimed by HPP.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
from pyhpp.constraints import LockedJoint
from pyhpp.core import Dichotomy, DiffusingPlanner, Problem, ProgressiveProjector, RandomShortcut
from pyhpp.pinocchio import Device, urdf

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pyrene_configs import BASE_BOUNDS, JOINTS, LOCKED, Q0, Q1, Q2  # noqa: E402

ERD = "package://example-robot-data/robots/talos_data"
NAME = "pyrene"
LEFT, RIGHT = f"{NAME}/leg_left_6_joint", f"{NAME}/leg_right_6_joint"
PLANNER_TIMEOUT_S = 60.0
SHORTCUT_ITER = 100
SAMPLE_STEP = 0.005


def _joint_pose(robot, q, joint: str) -> pin.SE3:
    model, data = robot.model(), pin.Data(robot.model())
    pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
    return pin.SE3(data.oMi[model.getJointId(joint)])


def _relative_com(robot, problem, q0: np.ndarray, left: pin.SE3):
    """``balance/relative-com``: HPP's partial CoM ``pyrene`` in the left ankle's frame, fixed at its Q0 value.

    The reference point is HPP's own partial CoM at Q0 (value ``R^T (c - p) - reference``, so the value of
    a constraint made with the Pinocchio CoM, plus that CoM, is HPP's): pyhpp 9.0.2's partial CoM of
    ``root_joint`` is not the whole robot's (z 0.639 m vs Pinocchio's 0.894 m at Q0), and the script's
    constraint is HPP's.
    """
    com = pin.centerOfMass(robot.model(), pin.Data(robot.model()), q0)
    guess = left.actInv(com)
    probe = problem.createRelativeComConstraint("balance/relative-com", NAME, LEFT, guess, [True] * 3)
    offset = np.asarray(probe.function()(q0).vector()).ravel()
    return problem.createRelativeComConstraint("balance/relative-com", NAME, LEFT, guess + offset, [True] * 3)


def build():
    """(robot, problem, q_init, q_goal): the script's problem, its ends projected and validated."""
    robot = Device(NAME)
    urdf.loadModel(robot, 0, NAME, "freeflyer", f"{ERD}/robots/talos_full_v2.urdf", f"{ERD}/srdf/talos.srdf",
                   pin.SE3.Identity())
    (x_lo, x_hi), (y_lo, y_hi), (z_lo, z_hi) = BASE_BOUNDS
    robot.setJointBounds(f"{NAME}/root_joint", [x_lo, x_hi, y_lo, y_hi, z_lo, z_hi] + [-1.0, 1.0] * 4)
    problem = Problem(robot)
    problem.clearConfigValidations()
    problem.addConfigValidation("CollisionValidation")
    problem.addPartialCom(NAME, [f"{NAME}/root_joint"])
    q0 = np.array(Q0, dtype=float)
    left, right = _joint_pose(robot, q0, LEFT), _joint_pose(robot, q0, RIGHT)
    balance = [
        _relative_com(robot, problem, q0, left),
        # pyhpp's M: the pose of the first joint in the second's frame (the value is 0 at q0 so)
        problem.createTransformationConstraint("balance/relative-pose", LEFT, RIGHT, right.actInv(left),
                                               [True] * 6),
        # frame 1 (in the world) = the left ankle at q0, frame 2 (in the ankle) = identity
        problem.createTransformationConstraint("balance/pose-left-foot", "", LEFT, left, pin.SE3.Identity(),
                                               [False, False, True, True, True, False]),
    ]
    for constraint in balance:
        value = np.asarray(constraint.function()(q0).vector()).ravel()
        assert np.abs(value).max() < 1e-9, (constraint.function().name(), value)
    rank = {joint: 7 + i for i, joint in enumerate(JOINTS)}
    locked = [LockedJoint(robot, f"{NAME}/{joint}", np.array([q0[rank[joint]]])) for joint in LOCKED]
    problem.errorThreshold = 1e-4  # ProblemSolver's defaults, which the script keeps
    problem.maxIterProjection = 20
    problem.addNumericalConstraintsToConfigProjector("proj", balance + locked)
    problem.pathValidation(Dichotomy(robot, 0.0))
    problem.pathProjector(ProgressiveProjector(problem.distance(), problem.steeringMethod(), 0.2))
    ends = []
    for q in (Q1, Q2):
        ok, projected, error = problem.applyConstraints(np.array(q, dtype=float))
        valid, report = problem.isConfigValid(projected)
        if not (ok and valid):
            raise RuntimeError(f"end configuration invalid: projected {ok}, error {error}, valid {valid} {report}")
        ends.append(np.asarray(projected))
    problem.initConfig(ends[0])
    problem.addGoalConfig(ends[1])
    return robot, problem, ends[0], ends[1], [balance, locked]


def path_length(path) -> float:
    """Sum of ||dq|| over the robot's joints (base excluded), the path sampled every SAMPLE_STEP."""
    length = path.length()
    ts = np.linspace(0.0, length, max(2, int(np.ceil(length / SAMPLE_STEP)) + 1))
    qs = [np.asarray(path.eval(float(t))[0]).ravel()[7:] for t in ts]
    return float(np.linalg.norm(np.diff(np.array(qs), axis=0), axis=1).sum())


def solve(problem, seed: int) -> dict:
    result = {"seed": seed, "success": False}
    ctypes.CDLL(None).srand(ctypes.c_uint(seed))  # HPP samples with C rand()
    planner = DiffusingPlanner(problem)
    planner.timeOut(PLANNER_TIMEOUT_S)
    start = time.perf_counter()
    try:
        raw = planner.solve()
    except Exception as exc:  # noqa: BLE001 - HPP raises when no path is found in time
        result["plan_time_s"] = time.perf_counter() - start
        result["error"] = str(exc).splitlines()[0][:200]
        return result
    result["plan_time_s"] = time.perf_counter() - start
    result["n_nodes"] = len(planner.roadmap().nodes())
    optimizer = RandomShortcut(problem)
    optimizer.maxIterations(SHORTCUT_ITER)
    start = time.perf_counter()
    optimized = optimizer.optimize(raw)
    result["optimize_time_s"] = time.perf_counter() - start
    result["raw_arm_path_length_rad"] = path_length(raw)
    result["arm_path_length_rad"] = path_length(optimized)
    result["success"] = True
    return result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", choices=["pyrene_on_the_ground"])
    parser.add_argument("seed", type=int)
    args = parser.parse_args(argv)
    start = time.perf_counter()
    _, problem, _, _, keep = build()
    build_time = time.perf_counter() - start
    result = solve(problem, args.seed)
    result.update(scene=args.scene, build_time_s=build_time)
    print(f"[hpp] {args.scene} seed {args.seed}: success={result['success']} "
          f"plan={result.get('plan_time_s', 0):.3f}s", file=sys.stderr, flush=True)
    print(json.dumps(result), flush=True)
    del keep
    return 0


if __name__ == "__main__":
    sys.exit(main())
