"""Per-node arrays of the roadmap, for nearest-node and connection-candidate queries.

A connection along a transition joins two nodes of different trees only when the states match
(a transition from one node's state to the other's) and the two lie on one leaf. Taking the
nearest nodes by joint distance alone, a node set down exactly where another tree holds its
objects is compared with that tree's nodes in unrelated states or with its objects elsewhere,
and the connection is never tried. So candidates are first filtered by two necessary
conditions, both vectorized:

- *linked states*: some transition goes from one of the node's states to one of the
  candidate's, or back (``linked[i, j]``);
- *same placements*: every object placed in both nodes' states is at the same world position
  (within :data:`SAME_PLACE`, 1 mm: a leaf keeps a placed object's coordinates, and two trees'
  placements of one leaf agree to the projection threshold). An object placed in two
  states joined by a transition is placed in the transition's containing state, whose leaf
  fixes its placement.

The exact test (``Transition.leaf_of`` equal, :meth:`Leaf.holds`) is then made on the few
nearest candidates left. Arrays grow geometrically; node ids index their rows.
"""

from __future__ import annotations

import numpy as np

SAME_PLACE = 1e-3


class NodeIndex:
    def __init__(self, world, graph, robot_q_mask: np.ndarray):
        self.robot_q_mask = robot_q_mask
        self.state_ids = {name: i for i, name in enumerate(graph.states)}
        n = len(self.state_ids)
        # an extra column/row (index n) stands for "no second state"
        self.linked = np.zeros((n + 1, n + 1), dtype=bool)
        for t in graph.transitions.values():
            i, j = self.state_ids[t.source], self.state_ids[t.target]
            self.linked[i, j] = self.linked[j, i] = True
        self.objects = list(world.objects)
        self._slices = [world.objects[o].q_slice for o in self.objects]
        self._placed_of_state = np.zeros((n + 1, len(self.objects)), dtype=bool)
        for name, state in graph.states.items():
            for k, obj in enumerate(self.objects):
                self._placed_of_state[self.state_ids[name], k] = obj in state.placed
        self.none = n
        self.count = 0
        self._robot_q = np.zeros((16, int(robot_q_mask.sum())))
        self._xyz = np.zeros((16, len(self.objects), 3))
        self._states = np.full((16, 2), n, dtype=int)

    def add(self, q: np.ndarray, state: str) -> None:
        if self.count == len(self._robot_q):
            self._robot_q = np.concatenate([self._robot_q, np.zeros_like(self._robot_q)])
            self._xyz = np.concatenate([self._xyz, np.zeros_like(self._xyz)])
            self._states = np.concatenate([self._states, np.full_like(self._states, self.none)])
        i = self.count
        self._robot_q[i] = q[self.robot_q_mask]
        for k, s in enumerate(self._slices):
            self._xyz[i, k] = q[s.start:s.start + 3]
        self._states[i, 0] = self.state_ids[state]
        self.count += 1

    def add_state(self, node_id: int, state: str) -> None:
        """A node found to lie in a second state as well (the last one recorded is kept)."""
        self._states[node_id, 1] = self.state_ids[state]

    def distances(self, q: np.ndarray) -> np.ndarray:
        """Squared robot-joint distance from ``q`` to every node (node id order)."""
        d = self._robot_q[:self.count] - q[self.robot_q_mask]
        return np.einsum("ij,ij->i", d, d)

    def candidates(self, node_id: int) -> np.ndarray:
        """Boolean mask over nodes: linked states and the same placements as ``node_id``."""
        states = self._states[:self.count]
        own = self._states[node_id]
        linked = self.linked[own[:, None], states[:, None, :]].any(axis=(1, 2))
        placed_here = self._placed_of_state[own[0]]
        both = self._placed_of_state[states[:, 0]] & placed_here
        apart = np.linalg.norm(self._xyz[:self.count] - self._xyz[node_id], axis=2) > SAME_PLACE
        return linked & ~(both & apart).any(axis=1)

    def placement_keys(self, node_id: int) -> tuple:
        """The node's placements to the millimetre (objects placed in its first state): a leaf label."""
        placed = self._placed_of_state[self._states[node_id, 0]]
        return tuple(np.round(self._xyz[node_id][placed] * 1e3).astype(int).ravel().tolist())
