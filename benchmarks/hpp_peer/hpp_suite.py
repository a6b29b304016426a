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
from pyhpp.core import Dichotomy, Progressive
from pyhpp.manipulation import Device, Graph, ManipulationPlanner, Problem, ProgressiveProjector, RandomShortcut, urdf
from pyhpp.manipulation.constraint_graph_factory import ConstraintGraphFactory
from pyhpp.manipulation.security_margins import SecurityMargins

ERD = "package://example-robot-data/robots"
ENV = "package://hpp_environments"
PLANNER_MAX_ITER = 5000
UNBOUNDED = 2**31 - 1  # HPP's default iteration limit is none: the timeout decides
PLANNER_TIMEOUT_S = 60.0
CONSTRUCTION_TIMEOUT_S = 120.0  # HPP's 2024 runs of construction-set-mrrt took 9-98 s (mean 37.8 s)
SHORTCUT_ITER = 100
PLACEMENT_MARGIN = 1e-3  # contact margin hpp-manipulation-corba gives placements (pyhpp's default: 1e-4)
BAXTER_PREPLACE_M = 0.05  # the factory's default preplacement distance (the script sets none)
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
    timeout_s: float = PLANNER_TIMEOUT_S  # the solve's wall-clock budget (the taskc spec's timeout_s)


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


def _robot_q(robot, prefix) -> list[int]:
    """q indices of the joints whose names start with ``prefix`` (a string or a tuple of them)."""
    model = robot.model()
    out = []
    for j in range(1, model.njoints):
        if model.names[j].startswith(prefix):
            out.extend(range(model.idx_qs[j], model.idx_qs[j] + model.nqs[j]))
    return out


def _finish(robot, problem, graph, q_init, q_goal, prefix, keep, projector_step=None,
            max_iterations=PLANNER_MAX_ITER, path_validation=None, project_ends=True,
            timeout_s=PLANNER_TIMEOUT_S) -> Scene:
    """Path validation (Dichotomy unless given), projector (none unless a step is given), ends
    projected on ``free`` (unless ``project_ends`` is False: the script's ends as given) and checked."""
    problem.constraintGraph(graph)
    problem.pathValidation(path_validation if path_validation is not None else Dichotomy(robot, 0.0))
    if projector_step is not None:
        problem.pathProjector(ProgressiveProjector(problem.distance(), problem.steeringMethod(), projector_step))
    free = graph.getState("free")
    ends = []
    for q in (q_init, q_goal):
        ok, err = True, 0.0
        q = np.asarray(q, dtype=float)
        if project_ends:
            ok, q, err = graph.applyStateConstraints(free, q)
        valid, report = problem.isConfigValid(q)
        if not (ok and valid):
            raise RuntimeError(f"end configuration invalid: error {err}, {report}")
        ends.append(np.asarray(q))
    problem.initConfig(ends[0])
    problem.addGoalConfig(ends[1])
    return Scene(robot, problem, graph, ends[0], ends[1], _robot_q(robot, prefix), max_iterations, keep,
                 timeout_s)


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
    The placements are made here with a 1 mm contact margin (``PLACEMENT_MARGIN``), what
    hpp-manipulation-corba passes and what the script's box height assumes (0.746 = table
    top 0.73 + half box 0.015 + 1 mm); with pyhpp's default margin (1e-4) the boxes start
    0.9 mm off their placement, which the states accept (threshold 1e-3) but the edges'
    path constraints (half of it) do not, so no extension from either end ever succeeded.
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
    table = ["table/pancake_table_table_top"]
    constraints = _contact_placements(graph, {n: [f"{n}/box_surface"] for n in boxes}, table,
                                      BAXTER_PREPLACE_M, PLACEMENT_MARGIN)
    factory = ConstraintGraphFactory(graph, constraints)
    factory.setGrippers(["baxter/r_gripper", "baxter/l_gripper"])
    factory.environmentContacts(table)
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
    return _finish(robot, problem, graph, q_init, q_goal, "baxter/", [locked, constraints],
                   max_iterations=UNBOUNDED)


def _contact_placements(graph, surfaces: dict, env_surfaces: list, preplace_m: float, margin: float) -> dict:
    """Placement, complement, hold and preplacement constraints of each object on ``env_surfaces``,
    under the names the factory looks for (``place_<o>``, ``place_<o>/complement``, ``/hold``,
    ``preplace_<o>``), made with contact ``margin``: the factory uses them instead of its own."""
    out = {}
    for name, own in surfaces.items():
        place, complement, hold = graph.createPlacementConstraint(f"place_{name}", own, env_surfaces, margin)
        out[f"place_{name}"], out[f"place_{name}/complement"] = place, complement
        if hold:
            out[f"place_{name}/hold"] = hold
        out[f"preplace_{name}"] = graph.createPrePlacementConstraint(f"preplace_{name}", own, env_surfaces,
                                                                    preplace_m, margin)
    return out


# --------------------------------------------------------------------------- construction-set-mrrt


@dataclass
class Rule:
    """HPP's ``Rule``: gripper patterns paired with handle patterns; ``link`` says whether the
    whole grasp state they describe exists (what the factory's ``Rules`` reads)."""

    grippers: list
    handles: list
    link: bool


#: The assembly sequence of the script (its default graph): the grasps added or removed in turn.
ASSEMBLY = [("add", "r0/gripper", "sphere0/handle"), ("add", "r1/gripper", "cylinder0/handle"),
            ("add", "cylinder0/magnet0", "sphere0/magnet"), ("remove", "r0/gripper", "sphere0/handle"),
            ("add", "r0/gripper", "sphere1/handle"), ("add", "cylinder0/magnet1", "sphere1/magnet"),
            ("remove", "r0/gripper", "sphere1/handle"), ("remove", "r1/gripper", "cylinder0/handle")]


def _state_rule(grasps, grippers) -> Rule:
    """The script's makeRule: the grasps' grippers hold their handles, every other gripper nothing."""
    named = [g for g, _ in grasps]
    return Rule(named + [g for g in grippers if g not in named], [h for _, h in grasps]
                + ["^$"] * (len(grippers) - len(named)), True)


def build_construction_set() -> Scene:
    """Two UR3s put two spheres on the magnets at a rod's ends and set the assembly down.

    The graph has the 9 states of the script's safe sequence (one rule per state, ``link``);
    custom placements (centre at z = 0.025, roll = pitch = 0; preplaced at 0.075); security
    margins 0.02 between robots and objects; Progressive path validation 0.02 and projector
    0.05; error threshold 1e-4, 40 projection iterations; joint bound validation removed.
    """
    robot = Device("2ur5-sphere")
    for name, placement in (("r0", pin.SE3(np.eye(3), np.array([-0.25, 0, 0]))),
                            ("r1", pin.SE3(pin.Quaternion(0, 0, 0, 1).matrix(), np.array([0.25, 0, 0])))):
        urdf.loadModel(robot, 0, name, "anchor", f"{ERD}/ur_description/urdf/ur3_gripper.urdf",
                       f"{ERD}/ur_description/srdf/ur3_gripper.srdf", placement)
        robot.setJointBounds(f"{name}/shoulder_pan_joint", [-math.pi, 4])
        robot.setJointBounds(f"{name}/shoulder_lift_joint", [-math.pi, 0])
        robot.setJointBounds(f"{name}/elbow_joint", [-2.6, 2.6])
    urdf.loadModel(robot, 0, "ground", "anchor", f"{ENV}/urdf/construction_set/ground.urdf",
                   f"{ENV}/srdf/construction_set/ground.srdf", IDENTITY)
    spheres, cylinders = ["sphere0", "sphere1"], ["cylinder0", "cylinder1"]
    for name in spheres + cylinders:
        part = "sphere" if name in spheres else "cylinder_08"
        urdf.loadModel(robot, 0, name, "freeflyer", f"{ENV}/urdf/construction_set/{part}.urdf",
                       f"{ENV}/srdf/construction_set/{part}.srdf", IDENTITY)
        robot.setJointBounds(f"{name}/root_joint", [-1, 1, -1, 1, -0.1, 1] + [-1.0001, 1.0001] * 4)
    objects = spheres + cylinders
    grippers = [f"{c}/magnet0" for c in cylinders] + [f"{c}/magnet1" for c in cylinders] + ["r0/gripper",
                                                                                            "r1/gripper"]
    handles = [[f"{s}/handle", f"{s}/magnet"] for s in spheres] + [[f"{c}/handle"] for c in cylinders]

    problem = Problem(robot)
    problem.clearConfigValidations()  # the script removes the joint bound validation
    problem.addConfigValidation("CollisionValidation")
    graph = Graph("assembly", robot, problem)
    graph.errorThreshold(1e-4)
    graph.maxIterations(40)
    place, free_xy_yaw = [False, False, True, True, True, False], [True, True, False, False, False, True]
    constraints = {}
    for name in objects:
        joint = f"{name}/root_joint"
        constraints[f"place_{name}"] = _absolute(robot, f"place_{name}", joint, [0, 0, 0.025], place, False)
        constraints[f"place_{name}/complement"] = _absolute(
            robot, f"place_{name}/complement", joint, [0, 0, 0.025], free_xy_yaw, True)
        constraints[f"preplace_{name}"] = _absolute(robot, f"preplace_{name}", joint, [0, 0, 0.075], place, False)
    grasps, rules = set(), [_state_rule([], grippers)]
    for action, gripper, handle in ASSEMBLY:
        (grasps.add if action == "add" else grasps.remove)((gripper, handle))
        rules.append(_state_rule(sorted(grasps), grippers))
    factory = ConstraintGraphFactory(graph, constraints)
    factory.setGrippers(grippers)
    factory.setObjects(objects, handles, [[] for _ in objects])
    factory.setRules(rules)
    factory.generate()
    margins = SecurityMargins(problem, factory, ["r0", "r1", *objects], robot)
    margins.defaultMargin = 0.02
    margins.apply()
    graph.initialize()
    arm = [math.pi / 6, -math.pi / 2, math.pi / 2, 0, 0, 0]
    c = math.sqrt(2) / 2
    at = {"sphere0": [0, -0.08, 0.025, 0, 0, 0, 1], "sphere1": [-0.05, -0.16, 0.025, 0, 0, 0, 1],
          "cylinder0": [0.45, -0.16, 0.025, 0, 0, 0, 1], "cylinder1": [0.5, -0.08, 0.025, 0, 0, 0, 1]}
    goal = {"sphere0": [-0.062, -0.15, 0.025, c, 0, -c, 0], "sphere1": [0.062, -0.15, 0.025, c, 0, c, 0],
            "cylinder0": [0, -0.15, 0.025, 0, 0, 0, 1], "cylinder1": at["cylinder1"]}
    q_init = arm + arm + sum((at[o] for o in objects), [])
    q_goal = arm + arm + sum((goal[o] for o in objects), [])
    return _finish(robot, problem, graph, q_init, q_goal, ("r0/", "r1/"), [constraints, margins],
                   projector_step=0.05, path_validation=Progressive(robot, 0.02), project_ends=False,
                   timeout_s=CONSTRUCTION_TIMEOUT_S)


SCENES = {"ur3_spheres": build_ur3_spheres, "baxter_boxes": build_baxter_boxes,
          "construction_set": build_construction_set}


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
    planner.timeOut(scene.timeout_s)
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
