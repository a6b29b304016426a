"""HPP's own benchmark scenes (hpp_benchmark, folder ``future/``) in HPP 9.0.2: solve one seed.

Runs INSIDE the HPP virtualenv (benchmarks/hpp_peer/.venv-hpp, pin 4.1), with the
environment of ``hpp_env.sh``; ``run_hpp.run_suite`` (any Python) starts it once per seed::

    benchmarks/hpp_peer/hpp_env.sh benchmarks/hpp_peer/.venv-hpp/bin/python \
        benchmarks/hpp_peer/hpp_suite.py ur3_spheres 3

One process per seed: pyhpp 9.0.2 crashes (SIGSEGV) when a second ManipulationPlanner
solves a graph that carries user-made implicit constraints in the same process, and a
fresh process makes every seed independent of the others. The scene is built before the
clock starts. stdout carries one JSON object (keys in README.md, "HPP's benchmark suite");
diagnostics go to stderr.

Each builder follows HPP's script for the scene (the model, not its text) with pyhpp's
API: the same models from example-robot-data and hpp-environments, joint bounds, locked
joints, handles, contact surfaces, placements, planner settings. The taskc side of the
race is the spec of the same name under specs/hpp_benchmark/.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from pyhpp.constraints import ComparisonType, ComparisonTypes, Implicit, LockedJoint, Transformation
from pyhpp.core import Dichotomy
from pyhpp.manipulation import Device, Graph, ManipulationPlanner, Problem, ProgressiveProjector, RandomShortcut, urdf
from pyhpp.manipulation.constraint_graph_factory import ConstraintGraphFactory

ERD = "package://example-robot-data/robots"
ENV = "package://hpp_environments"
PLANNER_MAX_ITER = 5000
UNBOUNDED = 2**31 - 1  # HPP's default iteration limit is none: the timeout decides
PLANNER_TIMEOUT_S = 60.0
SHORTCUT_ITER = 100
SAMPLE_STEP = 0.005  # path parameter step (HPP distance units) for the path lengths
IDENTITY = pin.SE3.Identity()


@dataclass
class Scene:
    """What a builder returns: the problem ready to solve and which q coordinates are the robot's."""

    robot: object
    problem: object
    graph: object
    q_init: np.ndarray
    q_goal: np.ndarray
    robot_q: list[int]  # q indices of the robot joints (the arm path length sums over them)
    max_iterations: int = PLANNER_MAX_ITER  # the script's setMaxIterPathPlanning, else HPP's unbounded
    keep: list = field(default_factory=list)  # Python objects HPP refers to but does not own


def _comparisons(kinds) -> ComparisonTypes:
    out = ComparisonTypes()
    for kind in kinds:
        out.append(kind)
    return out


def _absolute(robot, name: str, joint: str, xyz, mask, equality: bool) -> Implicit:
    """Implicit constraint on the pose of ``joint`` in the world, masked; fixed (= 0) or parameterized."""
    function = Transformation(name, robot, robot.model().getJointId(joint), IDENTITY,
                              pin.SE3(np.eye(3), np.array(xyz, dtype=float)), mask)
    kind = ComparisonType.Equality if equality else ComparisonType.EqualToZero
    return Implicit(function, _comparisons([kind] * sum(mask)), [True] * sum(mask))


def _robot_q(robot, prefix: str) -> list[int]:
    model = robot.model()
    out = []
    for j in range(1, model.njoints):
        if model.names[j].startswith(prefix):
            out.extend(range(model.idx_qs[j], model.idx_qs[j] + model.nqs[j]))
    return out


def _finish(robot, problem, graph, q_init, q_goal, prefix, keep, projector_step=None,
            max_iterations=PLANNER_MAX_ITER) -> Scene:
    """Path validation, projector (none unless a step is given), ends projected on ``free`` and checked."""
    problem.constraintGraph(graph)
    problem.pathValidation(Dichotomy(robot, 0.0))
    if projector_step is not None:
        problem.pathProjector(ProgressiveProjector(problem.distance(), problem.steeringMethod(), projector_step))
    free = graph.getState("free")
    ends = []
    for q in (q_init, q_goal):
        ok, q, err = graph.applyStateConstraints(free, np.asarray(q, dtype=float))
        valid, report = problem.isConfigValid(q)
        if not (ok and valid):
            raise RuntimeError(f"end configuration invalid: error {err}, {report}")
        ends.append(np.asarray(q))
    problem.initConfig(ends[0])
    problem.addGoalConfig(ends[1])
    return Scene(robot, problem, graph, ends[0], ends[1], _robot_q(robot, prefix), max_iterations, keep)


# --------------------------------------------------------------------------- ur3-spheres


def build_ur3_spheres() -> Scene:
    """UR3 exchanges two spheres on the ground; handle free about its x axis; custom placement.

    A sphere is placed when its centre is at z = 0.02 with roll = pitch = 0 (x, y, yaw are the
    leaf's parameters); preplaced at z = 0.1; lifting keeps x, y, yaw (the placement's complement
    added to the lift and put transitions). Path projector step 0.01, as the script.
    """
    robot = Device("ur3-spheres")
    urdf.loadModel(robot, 0, "ur3", "anchor", f"{ERD}/ur_description/urdf/ur3_gripper.urdf",
                   f"{ERD}/ur_description/srdf/ur3_gripper.srdf", IDENTITY)
    urdf.loadModel(robot, 0, "ground", "anchor", f"{ENV}/urdf/construction_set/ground.urdf",
                   f"{ENV}/srdf/construction_set/ground.srdf", IDENTITY)
    spheres = ["sphere0", "sphere1"]
    for name in spheres:
        urdf.loadModel(robot, 0, name, "freeflyer", f"{ENV}/urdf/construction_set/sphere.urdf",
                       f"{ENV}/srdf/construction_set/sphere.srdf", IDENTITY)
        robot.setJointBounds(f"{name}/root_joint", [-1, 1, -1, 1, -0.1, 1] + [-1.0001, 1.0001] * 4)
    robot.setJointBounds("ur3/shoulder_pan_joint", [-math.pi, 4])
    robot.setJointBounds("ur3/shoulder_lift_joint", [-math.pi, 0])
    robot.setJointBounds("ur3/elbow_joint", [-2.6, 2.6])
    for name in spheres:
        robot.handles()[f"{name}/handle"].mask = [True, True, True, False, True, True]

    problem = Problem(robot)
    graph = Graph("graph", robot, problem)
    graph.errorThreshold(1e-4)
    graph.maxIterations(40)
    place, free_xy_yaw = [False, False, True, True, True, False], [True, True, False, False, False, True]
    constraints = {}
    for name in spheres:
        joint = f"{name}/root_joint"
        constraints[f"place_{name}"] = _absolute(robot, f"place_{name}", joint, [0, 0, 0.02], place, False)
        constraints[f"place_{name}/complement"] = _absolute(
            robot, f"place_{name}/complement", joint, [0, 0, 0.02], free_xy_yaw, True)
        constraints[f"preplace_{name}"] = _absolute(robot, f"preplace_{name}", joint, [0, 0, 0.1], place, False)
    factory = ConstraintGraphFactory(graph, constraints)
    factory.setGrippers(["ur3/gripper"])
    factory.setObjects(spheres, [[f"{n}/handle"] for n in spheres], [[] for _ in spheres])
    factory.generate()
    for i, name in enumerate(spheres):
        for edge in (f"ur3/gripper > {name}/handle | f_23", f"ur3/gripper < {name}/handle | 0-{i}_32"):
            graph.addNumericalConstraintsToTransition(graph.getTransition(edge),
                                                      [constraints[f"place_{name}/complement"]])
    graph.initialize()
    arm = [math.pi / 6, -math.pi / 2, math.pi / 2, 0, 0, 0]
    at = {0.2: [0.2, 0, 0.02, 0, 0, 0, 1], 0.3: [0.3, 0, 0.02, 0, 0, 0, 1]}
    q_init = arm + at[0.2] + at[0.3]
    q_goal = arm + at[0.3] + at[0.2]
    return _finish(robot, problem, graph, q_init, q_goal, "ur3/", [constraints], projector_step=0.01)


# --------------------------------------------------------------------------- baxter-manipulation-boxes


def build_baxter_boxes() -> Scene:
    """Baxter exchanges two boxes on hpp_tutorial's table with either gripper.

    Fingers and head locked graph-wide; handle ``handle2`` and surface ``box_surface`` of
    hpp-environments' box; error threshold 1e-3; no path projector (the script sets none).
    """
    robot = Device("baxter-manip")
    urdf.loadModel(robot, 0, "baxter", "anchor", f"{ERD}/baxter_description/urdf/baxter.urdf",
                   f"{ERD}/baxter_description/srdf/baxter_manipulation.srdf",
                   pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.926])))
    urdf.loadModel(robot, 0, "table", "anchor", "package://hpp_tutorial/urdf/table.urdf",
                   "package://hpp_tutorial/srdf/table.srdf", IDENTITY)
    boxes = ["box0", "box1"]
    for name in boxes:
        urdf.loadModel(robot, 0, name, "freeflyer", f"{ENV}/urdf/baxter_benchmark/box.urdf",
                       f"{ENV}/srdf/baxter_benchmark/box.srdf", IDENTITY)
        robot.setJointBounds(f"{name}/root_joint", [-1, 0.5, -1, 2, 0.6, 1.9] + [-1, 1] * 4)
    problem = Problem(robot)
    graph = Graph("graph", robot, problem)
    graph.errorThreshold(1e-3)
    graph.maxIterations(40)
    factory = ConstraintGraphFactory(graph)
    factory.setGrippers(["baxter/r_gripper", "baxter/l_gripper"])
    factory.environmentContacts(["table/pancake_table_table_top"])
    factory.setObjects(boxes, [[f"{n}/handle2"] for n in boxes], [[f"{n}/box_surface"] for n in boxes])
    factory.generate()
    locks = {f"baxter/{side}_gripper_{finger}_finger_joint": value
             for side in "rl" for finger, value in (("l", 0.02), ("r", -0.02))}
    locks["baxter/head_pan"] = 0.0
    locked = [LockedJoint(robot, joint, np.array([value])) for joint, value in locks.items()]
    graph.addNumericalConstraintsToGraph(locked)
    graph.initialize()
    # The boxes start outside their own sampling bounds (x up to 0.5): the script validates
    # configurations for collisions only.
    problem.clearConfigValidations()
    problem.addConfigValidation("CollisionValidation")
    c = math.sqrt(2) / 2
    q_init = np.zeros(robot.model().nq)
    ranks = [robot.model().idx_qs[robot.model().getJointId(f"{n}/root_joint")] for n in boxes]
    at = ([0.7, 0.0, 0.746, 0, -c, 0, c], [0.8, 0.0, 0.746, 0, -c, 0, c])
    q_goal = q_init.copy()
    for i, rank in enumerate(ranks):
        q_init[rank:rank + 7] = at[i]
        q_goal[rank:rank + 7] = at[1 - i]
    for joint, value in locks.items():
        for q in (q_init, q_goal):
            q[robot.model().idx_qs[robot.model().getJointId(joint)]] = value
    # The script sets no iteration limit (HPP's default: none) and no path projector.
    return _finish(robot, problem, graph, q_init, q_goal, "baxter/", [locked], max_iterations=UNBOUNDED)


SCENES = {"ur3_spheres": build_ur3_spheres, "baxter_boxes": build_baxter_boxes}


# --------------------------------------------------------------------------- solving


def arm_path_length(path, robot_q: list[int]) -> float:
    """Sum of ||dq|| over the robot's coordinates, the path sampled every SAMPLE_STEP."""
    length = path.length()
    ts = np.linspace(0.0, length, max(2, math.ceil(length / SAMPLE_STEP) + 1))
    qs = []
    for t in ts:
        q, ok = path.eval(float(t))
        if not ok:
            raise RuntimeError(f"path evaluation failed at t={t}")
        qs.append(np.asarray(q).ravel()[robot_q])
    return float(np.linalg.norm(np.diff(np.array(qs), axis=0), axis=1).sum())


def solve(scene: Scene, seed: int) -> dict:
    """One ``ManipulationPlanner.solve()`` (timed), then a RandomShortcut of 100 iterations."""
    result = {"seed": seed, "success": False}
    ctypes.CDLL(None).srand(ctypes.c_uint(seed))  # HPP samples with C rand()
    planner = ManipulationPlanner(scene.problem)
    planner.maxIterations(scene.max_iterations)
    planner.timeOut(PLANNER_TIMEOUT_S)
    start = time.perf_counter()
    try:
        raw = planner.solve()
    except Exception as exc:  # noqa: BLE001 - HPP raises when no path is found in time
        result["plan_time_s"] = time.perf_counter() - start
        result["error"] = str(exc).splitlines()[0][:200]
        return result
    result["plan_time_s"] = time.perf_counter() - start
    optimizer = RandomShortcut(scene.problem)
    optimizer.maxIterations(SHORTCUT_ITER)
    start = time.perf_counter()
    optimized = optimizer.optimize(raw)
    result["optimize_time_s"] = time.perf_counter() - start
    result["raw_arm_path_length_rad"] = arm_path_length(raw, scene.robot_q)
    result["arm_path_length_rad"] = arm_path_length(optimized, scene.robot_q)
    result["success"] = True
    return result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", choices=sorted(SCENES))
    parser.add_argument("seed", type=int)
    args = parser.parse_args(argv)
    start = time.perf_counter()
    scene = SCENES[args.scene]()
    build_time = time.perf_counter() - start
    result = solve(scene, args.seed)
    result.update(scene=args.scene, build_time_s=build_time,
                  n_states=len(scene.graph.getStateNames()), n_edges=len(scene.graph.getTransitionNames()))
    print(f"[hpp] {args.scene} seed {args.seed}: success={result['success']} "
          f"plan={result.get('plan_time_s', 0):.3f}s", file=sys.stderr, flush=True)
    print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
