"""State pruning (paper III-E): drop states that are always in collision or that no sample reaches.

For each state, up to ``tries`` times: a random configuration
(``world.random_configuration``) is projected onto the state's constraints. The
first success decides:

* if a grasp (or pregrasp) of the state puts one of the gripper's own bodies
  (``GripperInfo.body_geometries``) in collision with the handle's object, the
  state is pruned with reason ``"collision"``: the grasp constraint fixes the
  relative pose of gripper and object, so every configuration of the state
  collides (one check at one projected configuration suffices, as in the paper);
* otherwise the state is kept, with the number of tries it took.

A state with no success in ``tries`` tries is pruned with reason ``"no-configuration"``.
Transitions touching a pruned state go with it, and so does the rest of their waypoint chain.
"""

from __future__ import annotations

import coal
import numpy as np

from taskc.graph.graph import ConstraintGraph, PrunedState
from taskc.graph.projector import Projector


def gripper_object_collisions(world, q: np.ndarray, gripper: str, obj: str) -> list[tuple[str, str]]:
    """Names of (gripper body, object geometry) pairs in collision at ``q`` (coal, no pair filter)."""
    world.update_geometry(q)
    model, data = world.collision_model, world.collision_data
    out = []
    request = coal.CollisionRequest()
    for a in world.grippers[gripper].body_geometries:
        for b in world.objects[obj].geometries:
            result = coal.CollisionResult()
            ta = coal.Transform3s(data.oMg[a].rotation, data.oMg[a].translation)
            tb = coal.Transform3s(data.oMg[b].rotation, data.oMg[b].translation)
            if coal.collide(model.geometryObjects[a].geometry, ta, model.geometryObjects[b].geometry, tb,
                            request, result):
                out.append((model.geometryObjects[a].name, model.geometryObjects[b].name))
    return out


def prune(graph: ConstraintGraph, tries: int, rng_seed: int = 0, projector: Projector | None = None) -> None:
    """Prune ``graph`` in place (see module docstring); fills ``graph.pruned`` and ``graph.tries``."""
    world = graph.world
    projector = projector or Projector(world, threshold=graph.threshold,
                                       max_iterations=world.spec.planner.max_projection_iterations)
    dead: set[str] = set()
    for index, state in enumerate(list(graph.states.values())):
        rng = np.random.default_rng([rng_seed, index])
        found = None
        for attempt in range(1, tries + 1):
            result = projector.project(world.random_configuration(rng), state.constraints)
            if result.success:
                found = (attempt, result.q)
                break
        if found is None:
            graph.pruned.append(PrunedState(state.name, state.kind, "no-configuration",
                                            f"no configuration satisfies its constraints in {tries} tries of "
                                            "random sample + projection", tries))
            dead.add(state.name)
            continue
        attempt, q = found
        checks = list(state.grasps)
        if state.kind == "pregrasp" and state.approach is not None:
            checks.append(state.approach)
        hits = []
        for g, h in checks:
            for a, b in gripper_object_collisions(world, q, g, world.handles[h].object):
                hits.append(f"{a} x {b} ({g} on {h})")
        if hits:
            graph.pruned.append(PrunedState(state.name, state.kind, "collision",
                                            "the gripper's own bodies always collide with the object: "
                                            + "; ".join(hits), attempt))
            dead.add(state.name)
            continue
        graph.tries[state.name] = attempt
        graph.sample_configurations[state.name] = q
    remove_states(graph, dead)


def remove_states(graph: ConstraintGraph, dead: set[str]) -> None:
    """Remove ``dead`` states, the transitions touching them and the rest of those transitions' chains."""
    if not dead:
        return
    broken_chains = {t.chain for t in graph.transitions.values()
                     if t.chain is not None and (t.source in dead or t.target in dead)}
    graph.transitions = {n: t for n, t in graph.transitions.items()
                         if t.source not in dead and t.target not in dead and t.chain not in broken_chains}
    graph.chains = {n: c for n, c in graph.chains.items() if n not in broken_chains}
    # Waypoints whose chains all died are useless too.
    used = {t.source for t in graph.transitions.values()} | {t.target for t in graph.transitions.values()}
    orphans = {n for n, s in graph.states.items() if s.is_waypoint and n not in used and n not in dead}
    for name in orphans:
        graph.pruned.append(PrunedState(name, graph.states[name].kind, "orphan",
                                        "every transition through it was removed with a pruned state", 0))
    graph.states = {n: s for n, s in graph.states.items() if n not in dead and n not in orphans}
