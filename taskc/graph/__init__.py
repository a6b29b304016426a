"""The constraint graph compiler (paper section III): states, waypoints, transitions, constraints.

Public API (see ``docs/graph.md``)::

    graph = build_graph(world, prune=True, rng_seed=0)      # or build_graph_from_spec("spec.yaml")
    graph.states["free"].constraints, graph.transitions["Loop | f"].leaf_of(q)
    Projector(world).project(q, transition.constraints_with_rhs(rhs))
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from taskc.errors import GraphError
from taskc.graph.builder import (
    GraphBuilder,
    attached_grasps,
    check_handles,
    count_grasp_states,
    goal_states,
    spec_location,
)
from taskc.graph.constraints import (
    Constraint,
    Placement,
    PlacementComplement,
    RelativePose,
    update_kinematics,
)
from taskc.graph.graph import ConstraintGraph, PrunedState, State, Transition
from taskc.graph.projector import ProjectionResult, Projector
from taskc.graph.prune import prune as prune_graph
from taskc.graph.weights import apply_transition_weights

__all__ = [
    "Constraint", "ConstraintGraph", "GraphError", "Placement", "PlacementComplement", "ProjectionResult",
    "Projector", "PrunedState", "RelativePose", "State", "Transition", "build_graph", "build_graph_from_spec",
    "count_grasp_states", "goal_configuration", "update_kinematics",
]


def goal_configuration(world) -> np.ndarray:
    """The initial configuration with the goal's object poses (and robot joints and floating-base poses when
    the goal gives them)."""
    from taskc.world.build import se3_from_pose

    q = world.initial_configuration()
    goal = world.spec.task.goal
    for robot, joints in goal.robots.items():
        for joint, value in joints.items():
            q[world.joint_q_index(robot, joint)] = value
    for robot, pose in goal.base_poses.items():  # a floating base's part of a whole-body goal
        q[world.bases[robot].q_slice] = pin.SE3ToXYZQUAT(se3_from_pose(pose))
    for name, placement in goal.objects.items():
        world.set_object_pose(q, name, se3_from_pose(placement.pose))
    for index, value in world.locked_q.items():
        q[index] = value
    return q


def _check_placements(graph: ConstraintGraph, q: np.ndarray, objects, where: str, tolerance: float) -> None:
    world = graph.world
    for name in objects:
        if name not in world.objects:
            continue
        place = graph.constraints.get(f"place_{name}")
        if place is None:
            continue
        error = place.error(q)
        if np.linalg.norm(error) > tolerance:
            pose = world.object_pose(q, name)
            height, tilt, outside = error[0], float(np.hypot(error[1], error[2])), error[3]
            why = []
            if abs(height) > tolerance:
                why.append(f"its contact surface is {height:+.4f} m from the support plane")
            if tilt > tolerance:
                why.append(f"it is tilted by {tilt:.3f} rad from resting flat")
            if outside > tolerance:
                why.append(f"its surface centre is {outside:.4f} m outside the support polygon shrunk by "
                           "the contact polygon's radius (the whole contact polygon must lie on the support)")
            surfaces = ", ".join(sorted({f"{p.object_surface} on {p.support_surface}" for p in place.pairs}))
            raise GraphError(
                f"{spec_location(world, ('task', where, 'objects', name))}: the {where} placement of `{name}` "
                f"(position {np.round(pose.translation, 4).tolist()}) matches no contact surface: "
                f"{'; '.join(why) or 'residual too large'} (candidates: {surfaces}; tolerance {tolerance:g})")


def build_graph(world, *, prune: bool = True, rng_seed: int = 0, tries: int | None = None) -> ConstraintGraph:
    """The constraint graph of ``world``; pruned (``spec.planner.pruning_tries`` tries) unless ``prune=False``.

    Bad input is found here, before planning, and raised as :class:`GraphError`
    naming the spec line: a handle no gripper may take, an initial or goal placement
    on no surface, rules (or pruning) that leave the goal unreachable.
    """
    check_handles(world)
    start = time.perf_counter()
    graph = GraphBuilder(world).build()
    apply_transition_weights(graph, world)
    graph.timings["build"] = time.perf_counter() - start
    spec = world.spec
    tolerance = max(graph.threshold, spec.task.goal.position_tolerance)
    q_init, q_goal = world.initial_configuration(), goal_configuration(world)
    _check_placements(graph, q_init, world.objects, "initial", tolerance)
    assembled = {world.handles[h].object for _, h in attached_grasps(graph, q_goal, tolerance)}
    _check_placements(graph, q_goal, [o for o in spec.task.goal.objects if o not in assembled], "goal", tolerance)
    if prune:
        start = time.perf_counter()
        prune_graph(graph, tries or spec.planner.pruning_tries, rng_seed)
        graph.timings["prune"] = time.perf_counter() - start
        graph.settings["rng_seed"] = rng_seed
    graph.settings["pruned"] = bool(prune)
    try:
        graph.initial_state = graph.state_of(q_init, tolerance, grasp_states_only=True).name
    except GraphError as error:
        raise GraphError(f"{spec_location(world, ('task', 'initial'))}: the initial configuration is in no state "
                         f"of the graph: {error}") from None
    graph.goal_states = goal_states(graph, q_goal, tolerance)
    _check_reachable(graph, q_init, q_goal, tolerance)
    return graph


def _check_reachable(graph: ConstraintGraph, q_init, q_goal, tolerance: float) -> None:
    world = graph.world
    reachable = graph.reachable_from(graph.initial_state)
    rules = world.spec.grasp_rules
    because = (f" with the grasp rules at {spec_location(world, ('grasp_rules',))}" if rules else "")
    pruned = f"; pruned: {', '.join(p.name for p in graph.pruned)}" if graph.pruned else ""
    if not any(s in reachable for s in graph.goal_states):
        raise GraphError(f"no goal state is reachable from the initial state `{graph.initial_state}`{because}"
                         f"{pruned}")
    for name in world.spec.task.goal.objects:
        if name not in world.objects:
            continue
        start, goal = world.object_pose(q_init, name), world.object_pose(q_goal, name)
        if np.linalg.norm(pin.log6(start.actInv(goal)).vector) <= tolerance:
            continue
        if not any(any(world.handles[h].object == name for _, h in graph.states[s].grasps) for s in reachable):
            index = list(world.spec.task.goal.objects).index(name)
            raise GraphError(
                f"{spec_location(world, ('task', 'goal', 'objects', name))}: object `{name}` must move "
                f"(goal {index + 1} of the task) but no state reachable from `{graph.initial_state}` grasps it"
                f"{because}{pruned}")


def build_graph_from_spec(path: str | Path, **kwargs) -> ConstraintGraph:
    """Load the spec at ``path``, build its world and its graph (``kwargs`` go to :func:`build_graph`)."""
    from taskc.world import build_world

    return build_graph(build_world(path), **kwargs)
