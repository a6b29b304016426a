"""Where a move that makes a masked grasp leaves the grasp's free rows: another tree's value.

A grasp whose handle has a ``mask`` (a sphere on a magnet turns freely; a cylinder may turn
about its axis in a hand) keeps its free rows constant on every leaf of a state that holds
it: ``g grasps h/complement`` is a leaf constraint, its right-hand side (the free relative
rotation, say) set when the grasp is made. Two trees that hold the grasp meet only on the
same value, and projecting a random configuration leaves it to wherever Newton lands (a
measure-zero chance of another tree's). So a move that makes such a grasp (held in its
target state, not in its source) aims, with probability :data:`P_OTHER_TREE` when another
tree holds the grasp somewhere, at the value of one of that tree's nodes: the complement
with that right-hand side joins the target's constraints. The values are recorded as nodes
are added (a root: each of its masked grasps; another node: those its parent did not hold).
Without masked grasps nothing is recorded and nothing drawn: the search is unchanged.
"""

from __future__ import annotations

import numpy as np

P_OTHER_TREE = 0.5


class GraspTargets:
    """Free-row values of masked grasps seen per tree, and the draw of a grasp move's aim."""

    def __init__(self, graph, rng: np.random.Generator):
        self.graph = graph
        self.rng = rng
        #: (gripper, handle) -> its complement constraint, for the masked grasps of the graph
        self.complements = {}
        for state in graph.states.values():
            for g, h in state.grasps:
                complement = graph.constraints.get(f"{g} grasps {h}/complement")
                if complement is not None:
                    self.complements[(g, h)] = complement
        #: (gripper, handle) -> [(tree, rhs)] in the order reached
        self.known: dict[tuple[str, str], list[tuple[int, np.ndarray]]] = {p: [] for p in self.complements}
        self._seen: set[tuple] = set()

    def record(self, tree: int, q: np.ndarray, grasps, before) -> None:
        """The free rows at ``q`` of the masked grasps in ``grasps`` that ``before`` lacked."""
        for pair in grasps:
            complement = self.complements.get(tuple(pair))
            if complement is None or pair in before:
                continue
            rhs = complement.rhs_of(q)
            key = (tuple(pair), tree, *np.round(rhs, 6).tolist())
            if key not in self._seen:
                self._seen.add(key)
                self.known[tuple(pair)].append((tree, rhs))

    def made(self, transition) -> list[tuple[str, str]]:
        """The masked grasps a transition makes: held in its target, not in its source."""
        if not self.complements:
            return []
        before = set(self.graph.states[transition.source].grasps)
        return [p for p in self.graph.states[transition.target].grasps
                if p in self.complements and p not in before]

    def aims(self, transition, own_root: int, root_of) -> list[tuple[object, np.ndarray]]:
        """``(complement, rhs)`` to add to the target of ``transition``, drawn per grasp it makes."""
        out = []
        for pair in self.made(transition):
            others = [rhs for tree, rhs in self.known[pair] if root_of(tree) != own_root]
            if others and self.rng.random() < P_OTHER_TREE:
                out.append((self.complements[pair], others[int(self.rng.integers(len(others)))]))
        return out
