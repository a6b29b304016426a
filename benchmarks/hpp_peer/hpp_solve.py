"""Solve the Panda-box reference scene with HPP (pyhpp), one JSON line per seed.

Runs INSIDE the HPP virtualenv (benchmarks/hpp_peer/.venv-hpp, pin 4.1), with
LD_LIBRARY_PATH and ROS_PACKAGE_PATH pointing into its cmeel.prefix; use
``hpp_env.sh`` or ``run_hpp.py``, which set both::

    benchmarks/hpp_peer/hpp_env.sh benchmarks/hpp_peer/.venv-hpp/bin/python \
        benchmarks/hpp_peer/hpp_solve.py 0 1 2 5-9

The scene and the planner settings are those of
shared/scenes/panda-box-hpp.md; README.md beside this file lists them and
the result keys. stdout carries only JSON: first ``{"graph": {...}}``, then
one object per seed. Diagnostics go to stderr.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import sys
import time

import numpy as np
import pinocchio as pin
from pyhpp.constraints import LockedJoint
from pyhpp.core import Dichotomy, Discretized, SimpleTimeParameterization
from pyhpp.manipulation import (
    Device,
    Graph,
    ManipulationPlanner,
    Problem,
    ProgressiveProjector,
    RandomShortcut,
    urdf,
)
from pyhpp.manipulation.constraint_graph_factory import ConstraintGraphFactory

# --- Scene (shared/scenes/panda-box-hpp.md) --------------------------------
PANDA_URDF = "package://example-robot-data/robots/panda_description/urdf/panda.urdf"
PANDA_SRDF = "package://hpp_tutorial/srdf/panda.srdf"
TABLE_URDF = "package://hpp_tutorial/urdf/table.urdf"
TABLE_SRDF = "package://hpp_tutorial/srdf/table.srdf"
BOX_URDF = "package://hpp_tutorial/urdf/box.urdf"
BOX_SRDF = "package://hpp_tutorial/srdf/box.srdf"
TABLE_ROOT = (-0.3, 0.0, -0.73)  # table top upper face at z = 0
BOX_BOUNDS = [0.0, 1.0, -0.8, 0.8, -0.1, 0.8] + [-1.0001, 1.0001] * 4
FINGER = 0.035
READY = [0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4]
BOX_A = (0.45, -0.15, 0.0251)
BOX_B = (0.45, 0.15, 0.0251)
PREPLACE_DISTANCE = 0.05
TCP_FRAME = "panda/panda_hand_tcp"
ARM = slice(0, 7)  # q = [j1..j7, finger1, finger2, box x y z qx qy qz qw]
BOX_XYZ = slice(9, 12)

# --- Planner settings ------------------------------------------------------
ERROR_THRESHOLD = 1e-4
PROJECTOR_MAX_ITER = 40
PROJECTOR_STEP = 0.05
PLANNER_MAX_ITER = 5000
PLANNER_TIMEOUT_S = 60.0
SHORTCUT_ITER = 100
SHORTCUT_LOOPS = 5

# --- Metrics -----------------------------------------------------------------
SAMPLE_STEP = 0.005  # path parameter step (HPP distance units) for sampling
LIFT_TOL = 1e-4  # the constraint error threshold: smaller deficits are noise
PLACE_Z = BOX_A[2]
PREPLACE_Z = PLACE_Z + PREPLACE_DISTANCE

_libc = ctypes.CDLL(None)


def log(*args):
    print(*args, file=sys.stderr, flush=True)


def build_scene(path_validation: str = "dichotomy"):
    """Device, problem, graph and the two end configurations of the scene."""
    robot = Device("panda-box")
    identity = pin.SE3.Identity()
    table_pose = pin.SE3(np.eye(3), np.array(TABLE_ROOT))
    urdf.loadModel(robot, 0, "panda", "anchor", PANDA_URDF, PANDA_SRDF, identity)
    urdf.loadModel(robot, 0, "table", "anchor", TABLE_URDF, TABLE_SRDF, table_pose)
    urdf.loadModel(robot, 0, "box", "freeflyer", BOX_URDF, BOX_SRDF, identity)
    robot.setJointBounds("box/root_joint", BOX_BOUNDS)

    problem = Problem(robot)
    graph = Graph("graph", robot, problem)
    graph.errorThreshold(ERROR_THRESHOLD)
    graph.maxIterations(PROJECTOR_MAX_ITER)
    factory = ConstraintGraphFactory(graph)
    factory.setGrippers(["panda/gripper"])
    factory.setObjects(["box"], [["box/handle"]], [["box/surface"]])
    factory.environmentContacts(["table/pancake_table_table_top"])
    factory.setPreplaceGuide(True)
    factory.setPreplacementDistance("box", PREPLACE_DISTANCE)
    factory.generate()
    fingers = [
        LockedJoint(robot, f"panda/panda_finger_joint{i}", np.array([FINGER])) for i in (1, 2)
    ]
    graph.addNumericalConstraintsToGraph(fingers)
    graph.initialize()
    problem.constraintGraph(graph)

    problem.pathProjector(
        ProgressiveProjector(problem.distance(), problem.steeringMethod(), PROJECTOR_STEP)
    )
    if path_validation == "dichotomy":
        problem.pathValidation(Dichotomy(robot, 0.0))
    else:  # pyhpp's own default, for comparison only
        problem.pathValidation(Discretized(robot, 0.05))
    problem.setParameter("ManipulationPlanner/extendStep", 1.0)
    problem.setParameter("PathOptimization/RandomShortcut/NumberOfLoops", SHORTCUT_LOOPS)

    free = graph.getState("free")
    ends = []
    for xyz in (BOX_A, BOX_B):
        q = np.array(READY + [FINGER, FINGER, *xyz, 0.0, 0.0, 0.0, 1.0])
        ok, q, err = graph.applyStateConstraints(free, q)
        valid, report = problem.isConfigValid(q)
        if not (ok and valid):
            raise RuntimeError(f"end configuration invalid: {err} {report}")
        ends.append(q)
    problem.initConfig(ends[0])
    problem.addGoalConfig(ends[1])
    return robot, problem, graph, ends[0], ends[1]


def graph_summary(graph) -> dict:
    states = sorted(graph.getStateNames())
    edges = sorted(graph.getTransitionNames())
    return {"n_states": len(states), "n_edges": len(edges), "states": states, "edges": edges}


def leaf_ranges(path, t0: float = 0.0) -> list[tuple[float, float]]:
    """Global parameter ranges of the elementary sub-paths of a (nested) path vector."""
    if type(path).__name__ != "Vector":
        return [(t0, t0 + path.length())]
    out = []
    for rank in range(path.numberPaths()):
        sub = path.pathAtRank(rank)
        out.extend(leaf_ranges(sub, t0))
        t0 = out[-1][1] if out else t0
    return out


def sample_params(leaves, step: float) -> np.ndarray:
    """Parameters every ``step`` inside each leaf, leaf ends included."""
    ts = [np.linspace(a, b, max(2, math.ceil((b - a) / step) + 1)) for a, b in leaves]
    return np.unique(np.concatenate(ts))


def transitions_along(path, leaves) -> list[str]:
    """Names of the graph transitions along the path, consecutive repeats merged."""
    names = []
    for a, b in leaves:
        if b - a <= 1e-12:
            continue
        name = Graph.transitionAtParam(path, 0.5 * (a + b)).name()
        if not names or names[-1] != name:
            names.append(name)
    return names


def grasp_runs(grasped: list[bool]) -> list[tuple[int, int]]:
    """(first, last) sample indices of each maximal run of grasped samples."""
    runs, start = [], None
    for i, g in enumerate(grasped + [False]):
        if g and start is None:
            start = i
        elif not g and start is not None:
            runs.append((start, i - 1))
            start = None
    return runs


def path_metrics(robot, graph, path) -> dict:
    model = robot.model()
    data = model.createData()
    tcp = model.getFrameId(TCP_FRAME)
    leaves = leaf_ranges(path)
    qs = []
    for t in sample_params(leaves, SAMPLE_STEP):
        q, ok = path.eval(float(t))
        if not ok:
            raise RuntimeError(f"path evaluation failed at t={t}")
        qs.append(np.asarray(q).ravel())
    qs = np.array(qs)
    tcp_xyz = []
    grasped = []
    for q in qs:
        pin.framesForwardKinematics(model, data, q)
        tcp_xyz.append(data.oMf[tcp].translation.copy())
        grasped.append(graph.getStateFromConfiguration(q) != "free")
    tcp_xyz = np.array(tcp_xyz)
    darm = np.diff(qs[:, ARM], axis=0)
    box = qs[:, BOX_XYZ]
    dbox = np.diff(box, axis=0)
    # Horizontal box motion while the box is below its preplace height: zero
    # when every lift and descent is vertical (a diagnostic only).
    low = (box[:-1, 2] < PREPLACE_Z - 1e-3) & (box[1:, 2] < PREPLACE_Z - 1e-3)
    runs = grasp_runs(grasped)
    # Lift cut: with vertical lift and descent a grasp cycle that takes the box
    # off the table moves it at least 2 x 0.05 plus the horizontal distance
    # between where it leaves and where it lands (0.40 m for A -> B).
    deficit = 0.0
    for i, j in runs:
        if box[i : j + 1, 2].max() < PLACE_Z + 1e-3:
            continue  # grasped and released without lifting
        need = 2 * PREPLACE_DISTANCE + float(np.linalg.norm(box[j, :2] - box[i, :2]))
        have = float(np.linalg.norm(dbox[i:j], axis=1).sum())
        deficit = max(deficit, need - have)
    box_len = float(np.linalg.norm(dbox, axis=1).sum())
    transitions = transitions_along(path, leaves)
    return {
        "arm_path_length_rad": float(np.linalg.norm(darm, axis=1).sum()),
        "arm_path_length_l1_rad": float(np.abs(darm).sum()),
        "tcp_path_length_m": float(np.linalg.norm(np.diff(tcp_xyz, axis=0), axis=1).sum()),
        "box_path_length_m": box_len,
        "box_low_xy_travel_m": float(np.linalg.norm(dbox[low, :2], axis=1).sum()),
        "lift_cut": bool(deficit > LIFT_TOL),
        "lift_cut_deficit_m": deficit,
        "n_grasp_cycles": len(runs),
        "useless_regrasp": len(runs) > 1,
        "n_transitions": len(transitions),
        "transitions": transitions,
        "n_samples": len(qs),
    }


def solve_seed(robot, problem, graph, seed: int) -> dict:
    result = {"seed": seed, "success": False}
    _libc.srand(ctypes.c_uint(seed))  # HPP samples with C rand()
    planner = ManipulationPlanner(problem)
    planner.maxIterations(PLANNER_MAX_ITER)
    planner.timeOut(PLANNER_TIMEOUT_S)
    t = time.perf_counter()
    try:
        raw = planner.solve()
    except Exception as exc:  # noqa: BLE001 - HPP raises when no path is found in time
        result["plan_time_s"] = time.perf_counter() - t
        result["error"] = str(exc).splitlines()[0][:200]
        return result
    result["plan_time_s"] = time.perf_counter() - t

    optimizer = RandomShortcut(problem)
    optimizer.maxIterations(SHORTCUT_ITER)
    t = time.perf_counter()
    opt = optimizer.optimize(raw)
    result["optimize_time_s"] = time.perf_counter() - t

    timing = SimpleTimeParameterization(problem)
    timing.order = 2
    timing.safety = 1.0
    timing.maxAcceleration = -1.0  # no acceleration bound: URDF velocity limits only
    t = time.perf_counter()
    timed = timing.optimize(opt)
    result["time_param_s"] = time.perf_counter() - t
    result["trajectory_duration_s"] = timed.length()
    result["raw_path_length"] = raw.length()
    result["opt_path_length"] = opt.length()
    result.update(path_metrics(robot, graph, opt))
    result["success"] = True
    return result


def parse_seeds(items: list[str]) -> list[int]:
    """``["0-2", "7,9"]`` -> ``[0, 1, 2, 7, 9]``."""
    seeds = []
    for part in ",".join(items).split(","):
        lo, sep, hi = part.strip().partition("-")
        if sep and lo:
            seeds.extend(range(int(lo), int(hi) + 1))
        elif part.strip():
            seeds.append(int(part))
    return seeds


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("seeds", nargs="+", help="seeds: 3, 0-49 or 1,4,7")
    ap.add_argument("--path-validation", choices=["dichotomy", "discretized"], default="dichotomy")
    args = ap.parse_args(argv)
    t = time.perf_counter()
    robot, problem, graph, _, _ = build_scene(args.path_validation)
    summary = graph_summary(graph)
    summary["build_time_s"] = time.perf_counter() - t
    summary["path_validation"] = args.path_validation
    print(json.dumps({"graph": summary}), flush=True)
    for seed in parse_seeds(args.seeds):
        try:
            res = solve_seed(robot, problem, graph, seed)
        except Exception as exc:  # noqa: BLE001 - one bad seed must not hide the rest
            res = {"seed": seed, "success": False, "error": repr(exc)[:200]}
        log(f"[hpp] seed {seed}: success={res['success']} plan={res.get('plan_time_s', 0):.3f}s")
        print(json.dumps(res), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
