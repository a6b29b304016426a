"""Where a put move sets an object down: the leaf parameters of its next placement.

A move that puts a held object down (the transition into a preplacement waypoint, HPP's
``g < h | ..._43``) ends on a leaf of the placement: the object's ``[x, y, yaw]`` in its
support polygon (``place_<o>/complement``, with the surface pair's index first when there
are several). Projecting a random arm configuration on the preplacement state leaves that
leaf to wherever Newton lands, which has two failures: the object is almost never set down
exactly where another tree holds it (a goal placement, an initial one, a buffer another tree
chose), so trees that meet in a state on different leaves never connect; and the placements
reached cluster near the current one. So the target of such a move is, by draw:

- *another tree's placement* of the object (probability :data:`P_OTHER_TREE` when some other
  tree holds the object somewhere): the rhs of ``place_<o>/complement`` at a node of that
  tree. The tree that reaches it then lies on that tree's leaf and the two can connect (a
  goal tree's root holds every object at its goal; a pick tree's root at its start);
- *a uniform placement* on a support (probability :data:`P_UNIFORM` of the rest): a surface
  pair (object face, support) drawn uniformly, a point uniform in
  the support polygon shrunk by the object polygon's radius (the placement's own margin,
  :mod:`taskc.graph.tolerances`), a yaw uniform in ``[-pi, pi)``. Buffer placements, needed
  when objects exchange places, arise from these;
- else no leaf is imposed (the planner's own guesses: near the current configuration, or
  ``q_rand``).

Placements are recorded per tree as nodes are added: a root records every placed object,
another node the objects placed in its state that were not in its parent's (the end of a
put). The target is projected on the aimed pair's rows (:class:`OnPair`): the placement
constraint itself uses its least-error pair, from which Newton would never turn the object
onto another face. Everything is drawn from the planner's generator: deterministic.
"""

from __future__ import annotations

import math

import numpy as np

from taskc.graph.constraints import Constraint

P_OTHER_TREE = 0.5
P_UNIFORM = 0.5
UNIFORM_TRIES = 30


class OnPair(Constraint):
    """A placement (or preplacement) constraint held to one of its surface pairs.

    :class:`~taskc.graph.constraints.Placement` uses the pair of least error at each
    evaluation, so Newton never turns an object onto another face; aiming at a placement on
    pair ``k`` (another face down, another support) projects on pair ``k``'s rows instead
    (the same value and Jacobian, :meth:`Placement.pair_rows`). Once there, pair ``k`` is the
    least-error pair, so the state's own constraint holds too.
    """

    def __init__(self, placement, index: int):
        super().__init__(f"{placement.name}@{index}", placement.model, placement.dim)
        self.kind = placement.kind
        self.placement = placement
        self.index = index
        self.angular = placement.angular

    def compute(self, data):
        return self.placement.pair_rows(self.index, data)


class ComplementOnPair(Constraint):
    """``[x, y, yaw]`` of :class:`~taskc.graph.constraints.PlacementComplement` on pair ``k``."""

    is_leaf = True

    def __init__(self, complement, index: int):
        super().__init__(f"{complement.name}@{index}", complement.model, 3)
        self.kind = complement.kind
        self.complement = complement
        self.index = index
        self.angular[-1] = True

    def compute(self, data):
        value, jacobian = self.complement.pair_rows(self.index, data)
        return value[-3:], jacobian[-3:]


class PlacementTargets:
    """Placement leaves seen per tree, and the draw of a put move's target leaf."""

    def __init__(self, graph, rng: np.random.Generator):
        self.graph = graph
        self.rng = rng
        self.complements = {}
        self.preplacements = {}
        for state in graph.states.values():
            for obj in state.placed + state.preplaced:
                name = f"place_{obj}/complement"
                if name in graph.constraints:
                    self.complements[obj] = graph.constraints[name]
            for c in state.constraints:
                if c.kind == "preplacement":
                    self.preplacements[c.object] = c
        #: object -> [(tree, rhs)]: distinct placements in the order they were reached
        self.known: dict[str, list[tuple[int, np.ndarray]]] = {o: [] for o in self.complements}
        self._seen: set[tuple] = set()
        self._views: dict[tuple[str, int], tuple[OnPair, ComplementOnPair]] = {}

    def put_object(self, transition) -> str | None:
        """The object a transition sets down (held in its source, preplaced in its target), if any."""
        target = self.graph.states[transition.target]
        source = self.graph.states[transition.source]
        for obj in target.preplaced:
            if obj not in source.placed and obj not in source.preplaced and obj in self.complements \
                    and obj in self.preplacements:
                return obj
        return None

    def record(self, obj: str, tree: int, q: np.ndarray) -> None:
        complement = self.complements.get(obj)
        if complement is None:
            return
        rhs = complement.rhs_of(q)
        key = (obj, tree, *np.round(rhs, 6).tolist())
        if key not in self._seen:
            self._seen.add(key)
            self.known[obj].append((tree, rhs))

    def draw(self, obj: str, own_root: int, root_of) -> tuple[int, np.ndarray] | None:
        """A target placement ``(pair index, [x, y, yaw])`` for setting ``obj`` down, or None.

        ``root_of(tree)`` maps a tree to its current root (trees merge)."""
        complement = self.complements[obj]
        others = [rhs for tree, rhs in self.known[obj] if root_of(tree) != own_root]
        if others and self.rng.random() < P_OTHER_TREE:
            rhs = others[int(self.rng.integers(len(others)))]
            return (int(round(rhs[0])), rhs[1:]) if complement.multi else (0, rhs)
        if self.rng.random() >= P_UNIFORM:
            return None
        return self._uniform(complement)

    def target_constraints(self, obj: str, aim: tuple[int, np.ndarray], constraints: list) -> list:
        """``constraints`` (``(constraint, rhs)`` of a target) with ``obj``'s preplacement held to
        the aimed pair and its ``[x, y, yaw]`` on that pair added."""
        index, values = aim
        key = (obj, index)
        if key not in self._views:
            self._views[key] = (OnPair(self.preplacements[obj], index),
                                ComplementOnPair(self.complements[obj], index))
        on_pair, complement = self._views[key]
        out = [(on_pair, rhs) if c is self.preplacements[obj] else (c, rhs) for c, rhs in constraints]
        return out + [(complement, np.asarray(values, dtype=float))]

    def _uniform(self, complement) -> tuple[int, np.ndarray] | None:
        pairs = complement.placement.pairs
        index = int(self.rng.integers(len(pairs)))
        pair = pairs[index]
        low, high = pair.polygon.min(axis=0), pair.polygon.max(axis=0)
        for _ in range(UNIFORM_TRIES):
            xy = self.rng.uniform(low, high)
            if pair.outside(xy)[0] == 0.0:
                return index, np.array([xy[0], xy[1], self.rng.uniform(-math.pi, math.pi)])
        return None
