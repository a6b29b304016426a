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
  tree; by preference (½ each) one whose other placed objects lie where they lie now (the node
  set down there is on that tree's leaf and can connect), else a root's (a goal tree's root
  holds every object at its goal, the start tree's at its start), else any;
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
from dataclasses import dataclass

import numpy as np

from taskc.graph.constraints import Constraint

P_OTHER_TREE = 0.5
P_UNIFORM = 0.5
UNIFORM_TRIES = 30
SAME_PLACE = 1e-3  # m: two placements of the other objects agree (a leaf keeps them exactly)


@dataclass
class Placed:
    """An object's placement reached in a tree: its leaf rhs, where the other placed objects lay."""

    tree: int
    rhs: np.ndarray
    others: dict[str, np.ndarray]
    root: bool


def _same_places(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return a.keys() == b.keys() and all(np.linalg.norm(a[o] - b[o]) <= SAME_PLACE for o in a)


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
        self.slices = {name: info.q_slice for name, info in graph.world.objects.items()}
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
        #: object -> distinct placements in the order they were reached
        self.known: dict[str, list[Placed]] = {o: [] for o in self.complements}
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

    def record(self, obj: str, tree: int, q: np.ndarray, placed: tuple[str, ...], root: bool) -> None:
        """``obj`` set down (or, at a root, lying) at ``q`` in a tree, with ``placed`` the objects
        in placement there: their positions make the leaf another tree's put may aim at."""
        complement = self.complements.get(obj)
        if complement is None:
            return
        rhs = complement.rhs_of(q)
        key = (obj, tree, *np.round(rhs, 6).tolist())
        if key not in self._seen:
            self._seen.add(key)
            others = {o: self._position(q, o) for o in placed if o != obj}
            self.known[obj].append(Placed(tree, rhs, others, root))

    def draw(self, obj: str, own_root: int, root_of, q: np.ndarray,
             placed: tuple[str, ...]) -> tuple[int, np.ndarray] | None:
        """A target placement ``(pair index, [x, y, yaw])`` for setting ``obj`` down from ``q``
        (``placed``: the objects lying there), or None.

        Among other trees' placements (``root_of(tree)`` maps a tree to its current root), by
        draw: one whose other objects lie where they lie at ``q`` (setting ``obj`` down there
        puts the node on that tree's leaf, ready to connect), else a root's (the goal's or the
        start's placement), else any."""
        complement = self.complements[obj]
        others = [p for p in self.known[obj] if root_of(p.tree) != own_root]
        if others and self.rng.random() < P_OTHER_TREE:
            here = {o: self._position(q, o) for o in placed if o != obj}
            matching = [p for p in others if _same_places(p.others, here)]
            roots = [p for p in others if p.root]
            pool = matching if matching and self.rng.random() < 0.5 else \
                roots if roots and self.rng.random() < 0.5 else others
            rhs = pool[int(self.rng.integers(len(pool)))].rhs
            return (int(round(rhs[0])), rhs[1:]) if complement.multi else (0, rhs)
        if self.rng.random() >= P_UNIFORM:
            return None
        return self._uniform(complement)

    def _position(self, q: np.ndarray, obj: str) -> np.ndarray:
        start = self.slices[obj].start
        return np.array(q[start:start + 3])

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
