"""Reachability up front: can some gripper grasp each object where the task places it?

Before any search, for every object that must move and for its initial and its goal
placement, the configurations that hold it there in a grasp are looked for directly:
for each (gripper, handle) pair of that object the graph keeps (a state grasps it), a Newton
projection (:class:`~taskc.graph.projector.Projector`) onto

    g grasps h,  place_o,  place_o/complement = its value at the placement,  balance

(the object stays on its support at the spec's ``[x, y, yaw]``; only the robots, and
objects that nothing constrains, move; a legged robot keeps its balance constraints,
:func:`~taskc.graph.balance.stance_constraints`: its feet where they stand, or sliding
together, its centre of mass over them, so a placement only a step would reach is refused),
from the spec's configuration and then from :data:`RESTARTS` random robot configurations (a
fixed seed: deterministic), every pair from one start before the next start. The arm's joint
limits hold
(the projector clamps). One success for one pair is enough; none for any pair means no
gripper can take the object there, and a search would only run out its timeout: that is
a :class:`~taskc.errors.GraphError` naming the object, its pose and the spec line.

`taskc graph` and `taskc plan` (:func:`taskc.plan.planner.plan_world`) run it after building the
graph (not :func:`~taskc.graph.build_graph` itself: a graph is a structure, whether the task
can be done is the planning question). This is kinematics only (no collision test): an
object that can be reached but only through an obstacle is left to the planner's failure
report. A few milliseconds per object when reachable (the first starts succeed); at most
``pairs x (RESTARTS + 1)`` projections when not (about a second for the Panda's one grasp).
"""

from __future__ import annotations

import numpy as np

from taskc.errors import GraphError
from taskc.graph.balance import stance_constraints

RESTARTS = 30


def grasp_pairs_of(graph, obj: str) -> list[tuple[str, str]]:
    """The (gripper, handle) pairs on ``obj`` that some state of ``graph`` holds, in graph order."""
    world = graph.world
    pairs = []
    for state in graph.states.values():
        for gripper, handle in state.grasps:
            if world.handles[handle].object == obj and (gripper, handle) not in pairs:
                pairs.append((gripper, handle))
    return pairs


def reachable(graph, q: np.ndarray, obj: str, seed: int = 0) -> tuple[bool, float]:
    """(some grasp of ``obj`` exists with ``obj`` where it is at ``q``, the best residual)."""
    from taskc.graph.projector import Projector

    place = graph.constraints.get(f"place_{obj}")
    complement = graph.constraints.get(f"place_{obj}/complement")
    if place is None or complement is None:
        return True, 0.0  # no placement of its own: nothing to say here
    rhs = complement.rhs_of(q)
    settings = graph.world.spec.planner
    projector = Projector(graph.world, settings.error_threshold, settings.max_projection_iterations)
    stance = stance_constraints(graph)  # a legged robot keeps its balance (and its feet where it may)
    stacks = [[graph.constraints[f"{g} grasps {h}"], place, (complement, rhs), *stance]
              for g, h in grasp_pairs_of(graph, obj) if f"{g} grasps {h}" in graph.constraints]
    rng = np.random.default_rng(seed)
    best = np.inf
    for attempt in range(RESTARTS + 1):  # every pair from one start before the next start
        start = q if attempt == 0 else _random_robots(graph.world, q, rng)
        for stack in stacks:
            result = projector.project(start, stack)
            if result.success:
                return True, result.residual
            best = min(best, result.residual)
    return False, best


def moving_objects(world, q_init: np.ndarray, q_goal: np.ndarray, tolerance: float) -> list[str]:
    """Objects the goal places elsewhere than ``q_init`` holds them (log6 distance > ``tolerance``)."""
    import pinocchio as pin

    out = []
    for name in world.spec.task.goal.objects:
        if name in world.objects:
            start, goal = world.object_pose(q_init, name), world.object_pose(q_goal, name)
            if np.linalg.norm(pin.log6(start.actInv(goal)).vector) > tolerance:
                out.append(name)
    return out


def check_reachability(graph, q_init: np.ndarray | None = None, from_spec: bool = True) -> None:
    """Raise :class:`GraphError` for the first object that must move and that no gripper can grasp
    at its goal placement or at its placement in ``q_init`` (default: the spec's initial
    configuration; ``from_spec`` False: a start elsewhere, e.g. a replan, whose placements are
    not the spec's and are not checked)."""
    from taskc.graph import goal_configuration
    from taskc.graph.builder import spec_location

    world = graph.world
    q_goal = goal_configuration(world)
    q_init = world.initial_configuration() if q_init is None else q_init
    tolerance = max(graph.threshold, world.spec.task.goal.position_tolerance)
    checks = (("goal", q_goal), ("initial", q_init)) if from_spec else (("goal", q_goal),)
    for obj in moving_objects(world, q_init, q_goal, tolerance):
        for where, q in checks:
            ok, residual = reachable(graph, q, obj)
            if ok:
                continue
            pose = world.object_pose(q, obj)
            pairs = ", ".join(f"`{g} grasps {h}`" for g, h in grasp_pairs_of(graph, obj))
            location = ("task", where, "objects", obj) if where == "goal" or \
                obj in world.spec.task.initial.objects else ("objects",)
            legged = (f" while the legged robot(s) {', '.join(world.bases)} keep their balance and their feet "
                      "where the balance mode keeps them (reaching further needs a step: walking is out of "
                      "scope)") if world.bases else ""
            raise GraphError(
                f"{spec_location(world, location)}: object `{obj}` cannot be grasped at its {where} "
                f"placement (position {np.round(pose.translation, 4).tolist()}, orientation xyzw "
                f"{np.round(pin_quaternion(pose), 4).tolist()}): no gripper reaches it{legged} ({pairs}: "
                f"{RESTARTS + 1} starts each, best residual {residual:.3g}); move the placement "
                "within the robots' reach, or the robots' `base_pose` closer")


def _random_robots(world, q: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A random configuration with every object where it is at ``q``."""
    out = world.random_configuration(rng)
    for info in world.objects.values():
        out[info.q_slice] = q[info.q_slice]
    return out


def pin_quaternion(pose) -> np.ndarray:
    import pinocchio as pin

    return pin.Quaternion(pose.rotation).coeffs()
