"""Build the states, waypoint states and transitions of the constraint graph (paper III-A to III-D).

States are the partial injections grippers -> handles allowed by the grasp rules
(a gripper holds at most one handle, a handle is held by at most one gripper);
without rules there are ``sum_m C(nh, m) ng! / (ng - m)!`` of them. Every object
not grasped in a state is in placement. Between a state ``S`` and ``S + (g, h)``:

* the object of ``h`` is placed in ``S``: waypoints ``pregrasp``, ``intersec``
  (grasped and placed), ``preplace`` (grasped, lifted by the preplacement
  distance); elementary transitions ``_01`` (other), ``_12`` (grasp), ``_23``
  (lift), ``_34`` (other) and back ``_43`` (other), ``_32`` (put), ``_21``
  (release), ``_10`` (other);
* the object is already held by another gripper (handover): one waypoint
  ``pregrasp``; ``_01`` (other), ``_12`` (grasp), back ``_21`` (release), ``_10`` (other).

Names are HPP's: ``g > h | <abbrev of S>_01`` ..., ``g < h | <abbrev of S + (g, h)>_43`` ...,
waypoints ``g > h | <abbrev>_pregrasp`` / ``_intersec`` / ``_preplace``, loops ``Loop | <abbrev>``;
abbreviations ``f`` (free) or ``i-j`` (gripper i holds handle j) joined with ``:``.

A legged (floating-base) robot adds its balance constraints (feet on the ground, centre of
mass over the support polygon: :mod:`taskc.graph.balance`) to every state, hence to the path
of every transition.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from taskc.errors import GraphError
from taskc.graph.balance import balance_constraints
from taskc.graph.constraints import Constraint, Placement, RelativePose, _SurfacePair
from taskc.graph.graph import ConstraintGraph, State, Transition
from taskc.graph.tolerances import PolygonEdges, contact_radius
from taskc.spec.rules import StateRules, allowed_grasps

# --------------------------------------------------------------------------- spec locations


def spec_location(world, path: tuple) -> str:
    """``file:line:column: dotted.path`` of a spec entry (see :meth:`SpecDocument.location`)."""
    return world.document.location(path)


# --------------------------------------------------------------------------- rules


def allowed_pairs(world) -> dict[tuple[str, str], int | None]:
    """Every allowed (gripper, handle) pair -> index of the rule that decided (None: no rule matched)."""
    return allowed_grasps(world.spec)


def forbidding_rule(world, handle: str) -> int | None:
    """Index of the last rule that forbids ``handle`` to some gripper, for messages."""
    last = None
    for i, rule in enumerate(world.spec.grasp_rules):
        if not rule.allow and any(re.fullmatch(p, handle) for p in rule.handles):
            last = i
    return last


def grasp_assignments(grippers: list[str], handles: list[str], allowed) -> list[tuple[tuple[str, str], ...]]:
    """All partial injections grippers -> handles made of allowed pairs, in a deterministic order."""
    out = []

    def recurse(i, used, current):
        if i == len(grippers):
            out.append(tuple(current))
            return
        recurse(i + 1, used, current)
        for h in handles:
            if h not in used and (grippers[i], h) in allowed:
                recurse(i + 1, used | {h}, current + [(grippers[i], h)])

    recurse(0, frozenset(), [])
    gripper_index = {g: i for i, g in enumerate(grippers)}
    handle_index = {h: i for i, h in enumerate(handles)}
    out.sort(key=lambda a: (len(a), [(gripper_index[g], handle_index[h]) for g, h in a]))
    return out


def carries_itself(grasps, gripper_object: dict[str, str], handle_object: dict[str, str]) -> bool:
    """True when objects' grippers hold each other's handles in a cycle (A holds B holds ... A).

    ``gripper_object`` maps an object's gripper to its object (robots' grippers are absent).
    """
    carrier: dict[str, set[str]] = {}
    for g, h in grasps:
        if g in gripper_object:
            carrier.setdefault(handle_object[h], set()).add(gripper_object[g])
    for start in carrier:
        seen, frontier = set(), set(carrier[start])
        while frontier:
            if start in frontier:
                return True
            seen |= frontier
            frontier = {c for o in frontier for c in carrier.get(o, ())} - seen
    return False


def state_assignments(world, allowed) -> list[tuple[tuple[str, str], ...]]:
    """The grasp states the graph has: the partial injections of allowed pairs (:func:`grasp_assignments`)
    that the spec's state rules allow and in which no objects hold each other in a cycle."""
    assignments = grasp_assignments(list(world.grippers), list(world.handles), allowed)
    rules = StateRules(world.spec)
    gripper_object = {g: info.object for g, info in world.grippers.items() if info.object is not None}
    if not rules.active and not gripper_object:
        return assignments
    handle_object = {h: info.object for h, info in world.handles.items()}
    return [a for a in assignments if rules(a) and not carries_itself(a, gripper_object, handle_object)]


def attached_grasps(graph, q: np.ndarray, tolerance: float) -> set[tuple[str, str]]:
    """The grasps by objects' grippers (magnets) of the graph's states that hold at ``q``."""
    world = graph.world
    pairs = {pair for state in graph.states.values() for pair in state.grasps
             if world.grippers[pair[0]].object is not None}
    return {(g, h) for g, h in pairs if np.linalg.norm(graph.constraints[f"{g} grasps {h}"].error(q)) <= tolerance}


def goal_states(graph, q_goal: np.ndarray, tolerance: float) -> list[str]:
    """Grasp states where each goal object rests: placed (no grasp of it), or held only by objects'
    grippers whose grasps hold at ``q_goal`` (an assembly). Without objects' grippers: the states
    where every goal object is placed."""
    world = graph.world
    goal = set(world.spec.task.goal.objects) & set(world.objects)
    held = attached_grasps(graph, q_goal, tolerance)
    attached = {world.handles[h].object for _, h in held}
    out = []
    for state in graph.states.values():
        if state.is_waypoint:
            continue
        grasps_of = {o: [p for p in state.grasps if world.handles[p[1]].object == o] for o in goal}
        if all((o in state.placed and o not in attached) if not grasps_of[o]
               else all(p in held for p in grasps_of[o]) for o in goal):
            out.append(state.name)
    return out


def count_grasp_states(ng: int, nh: int) -> int:
    """``sum_{m=0..min(ng,nh)} C(nh, m) ng! / (ng - m)!``: grasp states without rules."""
    from math import comb, perm

    return sum(comb(nh, m) * perm(ng, m) for m in range(min(ng, nh) + 1))


# --------------------------------------------------------------------------- builder


@dataclass
class _Names:
    grippers: list[str]
    handles: list[str]

    def abbrev(self, grasps) -> str:
        if not grasps:
            return "f"
        return ":".join(f"{self.grippers.index(g)}-{self.handles.index(h)}" for g, h in grasps)

    @staticmethod
    def state(grasps) -> str:
        if not grasps:
            return "free"
        return " : ".join(f"{g} grasps {h}" for g, h in grasps)


class GraphBuilder:
    """Builds a :class:`ConstraintGraph` (without pruning) from a :class:`~taskc.world.World`."""

    def __init__(self, world):
        self.world = world
        self.model = world.model
        self.settings = world.spec.planner
        self.constraints: dict[str, Constraint] = {}
        self.names = _Names(list(world.grippers), list(world.handles))
        self.object_of = {h: info.object for h, info in world.handles.items()}
        self.balance = [self._register(c) for c in balance_constraints(world, world.initial_configuration())] \
            if world.bases else []

    # ---------------------------------------------------------------- constraints

    def _register(self, constraint: Constraint) -> Constraint:
        self.constraints.setdefault(constraint.name, constraint)
        return self.constraints[constraint.name]

    def grasp(self, g: str, h: str) -> RelativePose:
        name = f"{g} grasps {h}"
        if name not in self.constraints:
            gi, hi = self.world.grippers[g], self.world.handles[h]
            self._register(RelativePose(name, self.model, gi.frame_id, hi.frame_id, mask=hi.mask, kind="grasp"))
        return self.constraints[name]

    def grasp_complement(self, g: str, h: str) -> Constraint | None:
        name = f"{g} grasps {h}/complement"
        if name not in self.constraints:
            complement = self.grasp(g, h).complement(name)
            if complement is None:
                return None
            self._register(complement)
        return self.constraints[name]

    def pregrasp(self, g: str, h: str) -> RelativePose:
        name = f"{g} pregrasps {h}"
        if name not in self.constraints:
            gi, hi = self.world.grippers[g], self.world.handles[h]
            offset = (gi.clearance + hi.clearance) * np.asarray(hi.approach_axis, dtype=float)
            self._register(RelativePose(name, self.model, gi.frame_id, hi.frame_id,
                                        target=pin.SE3(np.eye(3), offset), mask=hi.mask, kind="pregrasp"))
        return self.constraints[name]

    def _pairs(self, obj: str) -> list[_SurfacePair]:
        world = self.world
        supports = [s for s in world.surfaces.values() if s.owner is None]
        # Another object's surface supports this one when it faces up in its object's frame.
        for s in world.surfaces.values():
            if s.owner is not None and s.owner != obj:
                z = self.model.frames[s.frame_id].placement.rotation[:, 2]
                if z[2] > 0.5:
                    supports.append(s)
        pairs = []
        for name in world.objects[obj].surfaces:
            surface = world.surfaces[name]
            margin = contact_radius(surface.vertices_2d)
            for support in supports:
                if margin > PolygonEdges(support.vertices_2d).inradius():
                    continue  # the object polygon cannot lie inside this support in any pose
                pairs.append(_SurfacePair(name, support.name, surface.frame_id, support.frame_id,
                                          support.vertices_2d, support.owner is not None, margin))
        return pairs

    def placement(self, obj: str) -> Placement:
        name = f"place_{obj}"
        if name not in self.constraints:
            pairs = self._pairs(obj)
            if not pairs:
                index = [o.name for o in self.world.spec.objects].index(obj)
                raise GraphError(f"{spec_location(self.world, ('objects', index))}: object `{obj}` has no contact "
                                 "surface that can rest on an environment surface (or each is wider than every "
                                 "support: its whole polygon must fit inside one), so it can be neither "
                                 "placed nor released (add `contact_surfaces` to it and to `environment`)")
            self._register(Placement(name, self.model, obj, pairs, self.settings.placement_margin))
        return self.constraints[name]

    def preplacement(self, obj: str) -> Placement:
        name = f"preplace_{obj}"
        if name not in self.constraints:
            place = self.placement(obj)
            self._register(Placement(name, self.model, obj, place.pairs,
                                     self.settings.placement_margin + self.settings.preplacement_distance,
                                     kind="preplacement"))
        return self.constraints[name]

    def placement_complement(self, obj: str) -> Constraint:
        name = f"place_{obj}/complement"
        if name not in self.constraints:
            self._register(self.placement(obj).complement(name))
        return self.constraints[name]

    # ---------------------------------------------------------------- states

    def _state_constraints(self, grasps, placed, preplaced=(), extra=()) -> list[Constraint]:
        out = [self.grasp(g, h) for g, h in grasps]
        out += self.balance
        out += list(extra)
        out += [self.placement(o) for o in placed]
        out += [self.preplacement(o) for o in preplaced]
        return out

    def _placed(self, grasps) -> tuple[str, ...]:
        held = {self.object_of[h] for _, h in grasps}
        return tuple(o for o in self.world.objects if o not in held)

    def _leaf(self, state: State, guide: str | None = None) -> list[Constraint]:
        """Leaf constraints of a transition contained in ``state``: placed objects, masked grasps."""
        leaf = [self.placement_complement(o) for o in state.placed]
        if guide is not None and guide not in state.placed:
            leaf.append(self.placement_complement(guide))
        for g, h in state.grasps:
            complement = self.grasp_complement(g, h)
            if complement is not None:
                leaf.append(complement)
        return leaf

    def build(self) -> ConstraintGraph:
        allowed = allowed_pairs(self.world)
        assignments = state_assignments(self.world, allowed)
        states: dict[str, State] = {}
        for grasps in assignments:
            placed = self._placed(grasps)
            name = self.names.state(grasps)
            states[name] = State(name, "grasp-state", grasps, self._state_constraints(grasps, placed),
                                 self.names.abbrev(grasps), placed)
        waypoints: dict[str, State] = {}
        transitions: dict[str, Transition] = {}
        chains: dict[str, list[str]] = {}
        gripper_order = {g: i for i, g in enumerate(self.names.grippers)}

        def add(name, kind, source, target, containing, guide=None, chain=None):
            container = states.get(containing) or waypoints[containing]
            transitions[name] = Transition(
                name=name, kind=kind, source=source, target=target, weight=0.0 if kind == "loop" else 1.0,
                containing_state=containing, path_constraints=list(container.constraints),
                leaf_constraints=self._leaf(container, guide),
                short=source in waypoints, chain=chain)
            if chain is not None:
                chains.setdefault(chain, []).append(name)

        for state in list(states.values()):
            add(f"Loop | {state.abbrev}", "loop", state.name, state.name, state.name)

        for state in list(states.values()):
            free_grippers = [g for g in self.names.grippers if g not in {a for a, _ in state.grasps}]
            used = {h for _, h in state.grasps}
            for g in free_grippers:
                for h in self.names.handles:
                    if h in used or (g, h) not in allowed:
                        continue
                    after_grasps = tuple(sorted(state.grasps + ((g, h),), key=lambda p: gripper_order[p[0]]))
                    after = states.get(self.names.state(after_grasps))
                    if after is None:  # refused by the state rules
                        continue
                    obj = self.object_of[h]
                    forward = f"{g} > {h} | {state.abbrev}"
                    backward = f"{g} < {h} | {after.abbrev}"
                    pre = State(f"{forward}_pregrasp", "pregrasp", state.grasps,
                                self._state_constraints(state.grasps, state.placed, extra=[self.pregrasp(g, h)]),
                                f"{state.abbrev}_pregrasp", state.placed, (), (g, h), (state.name, after.name))
                    waypoints[pre.name] = pre
                    if obj in state.placed:
                        inter = State(f"{forward}_intersec", "intersec", after_grasps,
                                      self._state_constraints(after_grasps, state.placed),
                                      f"{state.abbrev}_intersec", state.placed, (), (g, h), (state.name, after.name))
                        preplace = State(f"{forward}_preplace", "preplace", after_grasps,
                                         self._state_constraints(after_grasps, after.placed, preplaced=(obj,)),
                                         f"{state.abbrev}_preplace", after.placed, (obj,), (g, h),
                                         (state.name, after.name))
                        waypoints[inter.name] = inter
                        waypoints[preplace.name] = preplace
                        add(f"{forward}_01", "other", state.name, pre.name, state.name, chain=forward)
                        add(f"{forward}_12", "grasp", pre.name, inter.name, state.name, chain=forward)
                        add(f"{forward}_23", "lift", inter.name, preplace.name, after.name, guide=obj, chain=forward)
                        add(f"{forward}_34", "other", preplace.name, after.name, after.name, chain=forward)
                        add(f"{backward}_43", "other", after.name, preplace.name, after.name, chain=backward)
                        add(f"{backward}_32", "put", preplace.name, inter.name, after.name, guide=obj,
                            chain=backward)
                        add(f"{backward}_21", "release", inter.name, pre.name, state.name, chain=backward)
                        add(f"{backward}_10", "other", pre.name, state.name, state.name, chain=backward)
                    else:
                        add(f"{forward}_01", "other", state.name, pre.name, state.name, chain=forward)
                        add(f"{forward}_12", "grasp", pre.name, after.name, state.name, chain=forward)
                        add(f"{backward}_21", "release", after.name, pre.name, state.name, chain=backward)
                        add(f"{backward}_10", "other", pre.name, state.name, state.name, chain=backward)

        all_states = dict(states)
        all_states.update(waypoints)
        spec = self.world.spec.planner
        return ConstraintGraph(
            world=self.world, states=all_states, transitions=transitions, constraints=self.constraints,
            chains=chains, threshold=spec.error_threshold,
            settings={"error_threshold": spec.error_threshold,
                      "max_projection_iterations": spec.max_projection_iterations,
                      "pruning_tries": spec.pruning_tries,
                      "placement_margin": spec.placement_margin,
                      "preplacement_distance": spec.preplacement_distance})


# --------------------------------------------------------------------------- checks


def check_handles(world) -> None:
    """Every handle must be allowed to some gripper (a handle no gripper may take is a spec error)."""
    allowed = allowed_pairs(world)
    for oi, obj in enumerate(world.spec.objects):
        for hi, handle in enumerate(obj.handles):
            name = f"{obj.name}/{handle.name}"
            if not any(h == name for _, h in allowed):
                rule = forbidding_rule(world, name)
                because = (f"; forbidden by {spec_location(world, ('grasp_rules', rule))}" if rule is not None
                           else "")
                raise GraphError(f"{spec_location(world, ('objects', oi, 'handles', hi))}: no gripper may grasp "
                                 f"handle `{name}`{because} (allow it in a rule, or remove the handle)")
    if not world.grippers and world.handles:
        raise GraphError(f"{spec_location(world, ('robots',))}: no robot has a gripper, so no handle can be grasped")

