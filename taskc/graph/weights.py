"""Transition weights from the spec (``planner.transition_weights``), HPP's ``graph.setWeight``.

The planner picks the move out of a node's state with probability proportional to its
weight (``taskc.plan.mrrt``); by default every transition weighs 1 and loops 0 (never
picked to explore, still used to connect), except the loop of a graph that has no other
transition (no objects: the task moves the robots only, along that loop). A rule
``{transitions: [regex, ...], weight: w}`` sets ``w`` on each elementary transition whose
name, or the name of the HPP waypoint edge it belongs to (``chain``: ``"g > h | f"`` for
``"g > h | f_01"`` ...), fully matches one of the regexes; rules apply in order, so the last
that matches decides (as grasp rules do).
"""

from __future__ import annotations

import re

from taskc.errors import GraphError
from taskc.graph.builder import spec_location


def apply_transition_weights(graph, world) -> None:
    """Set the weights the spec's rules give; a pattern matching no transition is a GraphError."""
    if len(graph.transitions) == 1:  # a robot-only task: its one loop is the only way to move
        next(iter(graph.transitions.values())).weight = 1.0
    for i, rule in enumerate(world.spec.planner.transition_weights):
        for j, pattern in enumerate(rule.transitions):
            regex = re.compile(pattern)
            matched = [t for t in graph.transitions.values()
                       if regex.fullmatch(t.name) or (t.chain is not None and regex.fullmatch(t.chain))]
            if not matched:
                names = sorted({t.chain or t.name for t in graph.transitions.values()})
                raise GraphError(
                    f"{spec_location(world, ('planner', 'transition_weights', i, 'transitions', j))}: pattern "
                    f"{pattern!r} matches no transition (names are HPP's, e.g. {', '.join(names[:4])})")
            for transition in matched:
                transition.weight = float(rule.weight)
