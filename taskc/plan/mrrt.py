"""Manipulation RRT (paper III; HPP's ManipulationPlanner is the reference algorithm).

Trees grow from the initial configuration (the spec's initial placements, or a given start
configuration and state: replanning during a run) and from the goal configuration(s).
One iteration: draw ``q_rand``; for each tree, take its node nearest to
``q_rand`` (robot-joint distance), choose one of the moves out of the node's
state by weight (a *move* is an HPP waypoint edge: the chain of elementary
transitions from a state to the next through its waypoint states, or a single
transition of weight > 0), and extend along it: for each elementary transition,
generate a target configuration on the current leaf that satisfies the
transition's target state (Newton projection of a guess: ``q_rand`` or the
current configuration for the first waypoint, the previous waypoint for the
next ones), build the projected straight path on the leaf (continuity-checked),
collision-check it (:class:`~taskc.plan.validation.PathValidator`). Every
configuration reached becomes a node. A loop (a transition within one state) aims at
``q_rand`` first and, when its path collides, keeps a collision-free first half, quarter or
eighth of it (HPP's extension keeps the valid part). New nodes are then connected to the
nearest nodes of the other trees when a transition links their states and both
lie on its leaf; a connection refused one way is not tried back along the reverse
transition. When the initial tree meets a goal tree (or, when the goal does not fix the
robots, reaches a configuration of a goal state with the goal's object poses), the path is
read off the roadmap.

A chain is stopped at its last waypoint when that configuration is already in the
chain's final state (the preplacement of a pick is in the grasp state): the
transport is then made by a connection, not by a random motion.

Goal trees grow with the same forward moves; their edges are reversed on
extraction, each transition replaced by its reverse (same containing state and
leaf, source and target swapped).

Determinism: every random draw comes from one ``numpy.random.Generator(seed)``;
iteration orders are list orders. Only the timeout (wall clock) can change a run: a run bounded
by ``max_iterations`` alone (``taskc plan --max-iterations N``) gives the same result anywhere.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from taskc.errors import PlanningError
from taskc.plan.context import PlanningContext
from taskc.plan.grasp_targets import GraspTargets
from taskc.plan.node_index import NodeIndex
from taskc.plan.path import PROJECTED_SPACING, Leaf, PathResult, grasped_objects, interpolate
from taskc.plan.stats import PlannerStats
from taskc.plan.targets import PlacementTargets
from taskc.plan.validation import PathValidator

#: targets are projected to this fraction of ``error_threshold`` (see :meth:`ManipulationRRT._step`)
TARGET_TOLERANCE = 0.25

#: a loop's colliding extension keeps its first half, quarter, ... up to this many halvings
PREFIX_HALVINGS = 3


#: leaves and leaf parameters kept by :meth:`ManipulationRRT._leaf` (the most recent first out last)
CACHED_LEAVES = 1024


def _remember(cache: dict, key, value) -> None:
    """Put ``value`` in ``cache``, dropping the oldest entry beyond :data:`CACHED_LEAVES`."""
    if len(cache) >= CACHED_LEAVES:
        cache.pop(next(iter(cache)))
    cache[key] = value


@dataclass
class Node:
    id: int
    q: np.ndarray
    states: list[str]  # the state it was reached in first, then others it is known to lie in
    tree: int


@dataclass
class Edge:
    source: int
    target: int
    transition: str
    path: PathResult


@dataclass
class Piece:
    """A straight projected piece on one transition (its leaf is that of ``qs[0]``)."""

    transition: str
    qs: list[np.ndarray]
    ss: list[float]

    def reversed(self, transition: str) -> Piece:
        return Piece(transition, list(reversed(self.qs)), [1.0 - s for s in reversed(self.ss)])


@dataclass
class PlanResult:
    success: bool
    pieces: list[Piece] = field(default_factory=list)
    stats: PlannerStats = field(default_factory=PlannerStats)
    q_init: np.ndarray | None = None
    plan_time_s: float = 0.0
    message: str = ""
    #: what ended the search: ``goal`` (solved), ``iterations`` (the iteration budget) or
    #: ``timeout`` (the wall clock: such a run is not reproducible by its seed)
    stopped_by: str = "goal"


class ManipulationRRT:
    """One planning run on ``graph`` of ``world`` (the module docstring).

    ``context`` (:class:`~taskc.plan.context.PlanningContext` of ``world``) brings the
    run's scratch data and the per-world constants and caches; without one the planner
    builds its own. Successive runs on one world may share a context (they then build
    the sphere model once); runs in parallel threads must not.
    """

    def __init__(self, world, graph, seed: int | None = None, timeout_s: float | None = None,
                 max_iterations: int | None = None, progress=None,
                 context: PlanningContext | None = None,
                 start: tuple[np.ndarray, str] | None = None):
        if context is not None and context.world is not world:
            raise ValueError("the planning context was built for another world")
        if start is not None and start[1] not in graph.states:
            raise PlanningError(f"the start state `{start[1]}` is not a state of the graph")
        settings = world.spec.planner
        self.world = world
        self.context = PlanningContext(world) if context is None else context
        self.graph = graph
        self.settings = settings
        self.seed = settings.seed if seed is None else int(seed)
        #: where the initial tree grows from: the spec's initial placements in the graph's initial
        #: state, or ``start`` (a configuration and its state, e.g. estimated during a run)
        self.start_q = None if start is None else np.array(start[0], dtype=float)
        self.start_state = graph.initial_state if start is None else start[1]
        self.stats = PlannerStats()
        # ``max_iterations`` given alone bounds the run by iterations only (a budget that gives the
        # same result on any machine); ``timeout_s`` may still be given beside it
        if timeout_s is None:
            timeout_s = float("inf") if max_iterations is not None else settings.timeout_s
        self.timeout_s = float(timeout_s)
        self.max_iterations = settings.max_iterations if max_iterations is None \
            else int(max_iterations)
        self.stats.timeout_s = None if self.timeout_s == float("inf") else self.timeout_s
        self.stats.max_iterations = self.max_iterations
        self.threshold = settings.error_threshold
        self.rng = np.random.default_rng(self.seed)
        self.validator = PathValidator(self.context, settings.validation_step)
        self.metric = self.validator.metric
        self.progress = progress
        self.nodes: list[Node] = []
        self.edges: list[Edge] = []
        self.adjacency: dict[int, list[int]] = {}
        self.parent: list[int] = []  # union-find over trees
        # per node (id order, grown geometrically): its tree, and whether a move leaves its states
        self._node_tree = np.zeros(16, dtype=int)
        self._node_movable = np.zeros(16, dtype=bool)
        self._goal_nodes: list[int] = []  # nodes :meth:`_is_goal` accepts
        self._leaf_cache: dict = {}  # (transition name, q bytes) -> Leaf (:meth:`_leaf`)
        self._rhs_cache: dict = {}  # (transition name, q bytes) -> leaf parameters
        self.robot_q_mask = np.zeros(world.nq, dtype=bool)  # over q: the robots' joints that move
        for indices in world.robot_q.values():
            self.robot_q_mask[indices] = True
        for index in world.locked_q:
            self.robot_q_mask[index] = False
        self._grasped = {name: grasped_objects(world, s) for name, s in graph.states.items()}
        self.index = NodeIndex(world, graph, self.robot_q_mask)  # nearest and connection queries
        self.validator.prepare([self._grasped[t.containing_state]
                                for t in graph.transitions.values()])
        self._moves = self._explorable_moves()
        self.targets = PlacementTargets(graph, self.rng)
        self.grasp_targets = GraspTargets(graph, self.rng)
        self._reverse = self._reverse_transitions()
        self._goal_objects = world.goal_object_poses()
        self._goal_fixes_robots = bool(world.spec.task.goal.robots)

    # ---------------------------------------------------------------- graph helpers

    def _explorable_moves(self) -> dict[str, list[tuple[list[str], float]]]:
        moves: dict[str, list[tuple[list[str], float]]] = {}
        for chain, names in self.graph.chains.items():
            first = self.graph.transitions[names[0]]
            if first.weight > 0:
                moves.setdefault(first.source, []).append((names, float(first.weight)))
            del chain
        for t in self.graph.transitions.values():
            if t.chain is None and t.weight > 0:
                moves.setdefault(t.source, []).append(([t.name], float(t.weight)))
        return moves

    def _reverse_transitions(self) -> dict[str, str]:
        out = {}
        for t in self.graph.transitions.values():
            if t.source == t.target:
                out[t.name] = t.name
                continue
            for u in self.graph.transitions.values():
                if (u.source == t.target and u.target == t.source
                        and u.containing_state == t.containing_state
                        and [c.name for c in u.leaf_constraints]
                        == [c.name for c in t.leaf_constraints]):
                    out[t.name] = u.name
                    break
        return out

    def _find(self, tree: int) -> int:
        while self.parent[tree] != tree:
            self.parent[tree] = self.parent[self.parent[tree]]
            tree = self.parent[tree]
        return tree

    def _add_node(self, q: np.ndarray, state: str, tree: int, parent: Node | None = None) -> Node:
        node = Node(len(self.nodes), q, [state], tree)
        placed = self.graph.states[state].placed
        before = () if parent is None else self.graph.states[parent.states[0]].placed
        for obj in placed:
            if obj not in before:  # a root, or the end of a put: a placement other trees may aim at
                self.targets.record(obj, tree, q, placed, parent is None)
        self.grasp_targets.record(tree, q, self.graph.states[state].grasps,
                                  () if parent is None else self.graph.states[parent.states[0]].grasps)
        self.nodes.append(node)
        if node.id == len(self._node_tree):
            self._node_tree = np.concatenate([self._node_tree, np.zeros_like(self._node_tree)])
            self._node_movable = np.concatenate([self._node_movable,
                                                 np.zeros_like(self._node_movable)])
        self._node_tree[node.id] = tree
        self._node_states_changed(node)
        self.index.add(q, state)
        self.adjacency[node.id] = []
        self.stats.nodes += 1
        self.stats.reached_states.add(state)
        return node

    def _node_states_changed(self, node: Node) -> None:
        """Update the per-node flags that depend on the node's states (movable, a goal)."""
        self._node_movable[node.id] = any(s in self._moves for s in node.states)
        if node.id not in self._goal_nodes and self._is_goal(node):
            self._goal_nodes.append(node.id)

    def _add_edge(self, a: Node, b: Node, transition: str, path: PathResult) -> None:
        self.edges.append(Edge(a.id, b.id, transition, path))
        self.adjacency[a.id].append(len(self.edges) - 1)
        self.adjacency[b.id].append(len(self.edges) - 1)

    def _residual(self, state: str, q: np.ndarray) -> float:
        return self.graph.states[state].residual(q)

    # ---------------------------------------------------------------- start and goal

    def _project_on_state(self, q: np.ndarray, state: str, what: str) -> np.ndarray:
        from taskc.graph import Projector

        # a quarter of the threshold, as targets: a root is one end of connections and of the plan
        projector = Projector(self.world, TARGET_TOLERANCE * self.threshold,
                              self.settings.max_projection_iterations)
        result = projector.project(q, self.graph.states[state].constraints)
        if not result.success:
            raise PlanningError(f"the {what} configuration cannot be projected on state `{state}` "
                                f"(residual {result.residual:.3g})")
        if not self.context.is_collision_free(result.q):
            pairs = ", ".join(f"{a} / {b}" for a, b in self.context.colliding_pairs(result.q))
            raise PlanningError(f"the {what} configuration is in collision: {pairs}")
        return result.q

    def _goal_configurations(self, q_init: np.ndarray) -> list[np.ndarray]:
        from taskc.graph import goal_configuration

        q = goal_configuration(self.world)
        goals = []
        state = self.graph.goal_states[0] if self.graph.goal_states else None
        if state is None:
            raise PlanningError("the graph has no goal state")
        try:
            goals.append(self._project_on_state(q, state, "goal"))
        except PlanningError:
            if self._goal_fixes_robots:
                raise
        if not self._goal_fixes_robots:
            # a few more goal configurations: random robot postures with the goal objects
            for _ in range(200):
                if len(goals) >= 3:
                    break
                candidate = self.world.random_configuration(self.rng)
                for info in self.world.objects.values():
                    candidate[info.q_slice] = q[info.q_slice]
                try:
                    goals.append(self._project_on_state(candidate, state, "goal"))
                except PlanningError:
                    continue
        if not goals:
            raise PlanningError("no collision-free goal configuration found")
        return goals

    def _is_goal(self, node: Node) -> bool:
        if self._goal_fixes_robots:
            return False
        if not any(s in self.graph.goal_states for s in node.states):
            return False
        goal = self.world.spec.task.goal
        for name, pose in self._goal_objects.items():
            error = pin.log6(pose.actInv(self.world.object_pose(node.q, name))).vector
            if np.linalg.norm(error[:3]) > goal.position_tolerance or \
                    np.linalg.norm(error[3:]) > goal.orientation_tolerance:
                return False
        return True

    # ---------------------------------------------------------------- extension

    def _leaf(self, transition, q0, constraints=None) -> Leaf:
        """The leaf of ``transition`` through ``q0`` (its constraints with ``q0``'s leaf
        parameters), or the set ``constraints`` with ``q0``'s objects. Leaves of the first kind are
        kept for the last :data:`CACHED_LEAVES` (transition, q0): a node is extended and joined
        many times along the same transitions, and a leaf is a function of the two alone."""
        grasped = self._grasped[transition.containing_state]
        if constraints is not None:
            return Leaf(self.context, transition, q0, grasped, self.threshold,
                        self.settings.max_projection_iterations, constraints)
        key = (transition.name, q0.tobytes())
        leaf = self._leaf_cache.get(key)
        if leaf is None:
            leaf = Leaf(self.context, transition, q0, grasped, self.threshold,
                        self.settings.max_projection_iterations,
                        transition.constraints_with_rhs(self._leaf_params(transition, q0)))
            _remember(self._leaf_cache, key, leaf)
        return leaf

    def _leaf_params(self, transition, q: np.ndarray) -> np.ndarray:
        """``transition.leaf_of(q)``, read-only, kept for the last :data:`CACHED_LEAVES` calls."""
        key = (transition.name, q.tobytes())
        rhs = self._rhs_cache.get(key)
        if rhs is None:
            rhs = transition.leaf_of(q)
            rhs.flags.writeable = False
            _remember(self._rhs_cache, key, rhs)
        return rhs

    def _step(self, transition, q0: np.ndarray, guesses: list[np.ndarray], tree: int):
        """One elementary transition from ``q0``: (target q, path) or (None, reason).

        A transition that sets an object down aims at a placement leaf drawn by
        :class:`~taskc.plan.targets.PlacementTargets` (another tree's, or uniform on a support)."""
        stats = self.stats
        stats.transition(transition.name).tried += 1
        target_state = self.graph.states[transition.target]
        rhs = self._leaf_params(transition, q0)
        target_constraints = [(c, None) for c in target_state.constraints] + \
            transition.split_leaf(rhs)
        leaf = self._leaf(transition, q0)
        put = self.targets.put_object(transition)
        aim = None if put is None else self.targets.draw(
            put, self._find(tree), self._find, q0, self.graph.states[transition.source].placed)
        if aim is not None:
            target_constraints = self.targets.target_constraints(put, aim, target_constraints)
        target_constraints += self.grasp_targets.aims(transition, self._find(tree), self._find)
        # Targets are projected to a quarter of the threshold (the rows Newton solves; those the leaf
        # keeps constant keep their error): two trees' nodes joined on "one"
        # leaf then differ by well under it, and so does every sample between them (a connection
        # accepts a node whose residual on the other's leaf is below the threshold; timing and
        # the checker re-test the samples between at the threshold).
        target_leaf = self._leaf(transition, q0, target_constraints)
        target_leaf.newton_tolerance = TARGET_TOLERANCE * self.threshold
        start = time.perf_counter()
        q_target = None
        for guess in guesses:
            stats.projections += 1
            q, ok = target_leaf.project(guess)
            if ok and self._residual(transition.target, q) < self.threshold:
                q_target = q
                break
        stats.time_projection_s += time.perf_counter() - start
        if q_target is None:
            stats.failure(transition.name, "projection")
            return None, "projection"
        self.validator.use_leaf(leaf.grasped)
        start = time.perf_counter()
        free = self.validator.is_free_fast(q_target)
        stats.time_collision_s += time.perf_counter() - start
        if not free:
            stats.failure(transition.name, "target-collision", self.validator.last_collision_pairs)
            return None, "target-collision"
        start = time.perf_counter()
        path = interpolate(leaf, q0, q_target, self.validator.step, self.metric)
        stats.time_projection_s += time.perf_counter() - start
        if not path.ok:
            reason = "path-projection" if path.reason == "projection" else path.reason
            stats.failure(transition.name, reason)
            return None, path.reason
        start = time.perf_counter()
        collides = self.validator.path_collision(path.qs, leaf.follow)
        stats.time_collision_s += time.perf_counter() - start
        if collides:
            stats.failure(transition.name, "collision", self.validator.last_collision_pairs)
            if transition.source != transition.target:
                return None, "collision"
            q_target, path = self._valid_prefix(leaf, target_leaf, path)
            if q_target is None:
                return None, "collision"
        stats.transition(transition.name).succeeded += 1
        return q_target, path

    def _valid_prefix(self, leaf: Leaf, target_leaf: Leaf, path: PathResult):
        """A loop's extension that collides keeps a collision-free beginning of its path (HPP's
        extension keeps the valid part): the first half, then the first quarter, ... of its
        parameter, up to :data:`PREFIX_HALVINGS` times, the end point re-projected to the
        targets' tolerance; (end q, path) or (None, None) when no prefix is free.

        A loop stays in its state: every point of its leaf satisfies the target state, so a
        prefix is an extension like the whole (it only reaches less far)."""
        stats = self.stats
        qs, ss = path.qs, path.s
        q0, q1 = qs[0], qs[-1]
        for halving in range(1, PREFIX_HALVINGS + 1):
            s_end = 0.5 ** halving
            keep = [k for k, s in enumerate(ss) if s < s_end]
            start = time.perf_counter()
            q_end, ok = leaf.point(q0, q1, s_end)
            if ok:
                q_end, ok = target_leaf.project(q_end)
            stats.time_projection_s += time.perf_counter() - start
            if not ok or self.metric.distance(qs[keep[-1]], q_end) > \
                    self.validator.step * PROJECTED_SPACING * (1.0 + 1e-9):
                return None, None
            prefix = PathResult(True, [qs[k] for k in keep] + [q_end],
                                [ss[k] for k in keep] + [s_end], "", 0)
            start = time.perf_counter()
            collides = self.validator.path_collision(prefix.qs, leaf.follow)
            stats.time_collision_s += time.perf_counter() - start
            if not collides:
                return q_end, prefix
        return None, None

    def _extend(self, node: Node, move: list[str], q_rand: np.ndarray) -> list[Node]:
        created = []
        current = node
        q = node.q
        for i, name in enumerate(move):
            transition = self.graph.transitions[name]
            last = i == len(move) - 1 and i > 0
            if last and self._residual(transition.target, q) < self.threshold:
                # the last waypoint is already in the final state
                current.states.append(transition.target)
                self._node_states_changed(current)
                self.index.add_state(current.id, transition.target)
                self.stats.reached_states.add(transition.target)
                break
            if i == 0:
                loop = transition.source == transition.target
                near = q.copy()
                near[self.robot_q_mask] += self.rng.normal(scale=0.05,
                                                           size=int(self.robot_q_mask.sum()))
                self.world.normalize_unit_complex(near)  # a planar base's or continuous joint's (cos, sin)
                guesses = [near, q_rand] if self.rng.random() < 0.7 and not loop else [q_rand, near]
            else:
                guesses = [q, q_rand]
            q_target, path = self._step(transition, q, guesses, current.tree)
            if q_target is None:
                break
            new = self._add_node(q_target, transition.target, current.tree, current)
            self._add_edge(current, new, name, path)
            created.append(new)
            current, q = new, q_target
        return created

    # ---------------------------------------------------------------- connection

    def _leaf_equal(self, transition, qa, qb) -> bool:
        if not transition.leaf_constraints:
            return True
        ra, rb = self._leaf_params(transition, qa), self._leaf_params(transition, qb)
        start = 0
        total = 0.0
        for c in transition.leaf_constraints:
            d = c.difference(ra[start:start + c.dim].copy(), rb[start:start + c.dim])
            total += float(d @ d)
            start += c.dim
        return total ** 0.5 < self.threshold

    def _try_connect(self, a: Node, b: Node, tried: set[str] | None = None,
                     skip: set[str] = frozenset()) -> bool:
        """Join ``a`` to ``b`` along a transition from one of ``a``'s states into one of ``b``'s, on
        one leaf: the first whose projected path is collision-free becomes an edge. The names of
        the transitions whose paths were built are added to ``tried``; those in ``skip`` are not
        tried (:meth:`_connect`: the reverse of a path already refused is that path)."""
        for state in a.states:
            for transition in self.graph.transitions_from(state):
                if transition.name in skip:
                    continue
                # b must have been reached in the target state (not merely satisfy it): a connection
                # never skips a waypoint (e.g. a descent onto the table straight into a
                # grasp-placement)
                if transition.target not in b.states \
                        or self._residual(transition.target, b.q) >= self.threshold:
                    continue
                if not self._leaf_equal(transition, a.q, b.q):
                    continue
                self.stats.connections_tried += 1
                leaf = self._leaf(transition, a.q)
                if not leaf.holds(b.q):
                    continue
                self.stats.transition(transition.name).tried += 1
                if tried is not None:
                    tried.add(transition.name)
                start = time.perf_counter()
                path = interpolate(leaf, a.q, b.q, self.validator.step, self.metric)
                self.stats.time_projection_s += time.perf_counter() - start
                if not path.ok:
                    self.stats.failure(transition.name, path.reason)
                    continue
                self.validator.use_leaf(leaf.grasped)
                start = time.perf_counter()
                collides = self.validator.path_collision(path.qs, leaf.follow)
                self.stats.time_collision_s += time.perf_counter() - start
                if collides:
                    self.stats.failure(transition.name, "collision",
                                       self.validator.last_collision_pairs)
                    continue
                self.stats.transition(transition.name).succeeded += 1
                self.stats.connections_made += 1
                self._add_edge(a, b, transition.name, path)
                self.parent[self._find(b.tree)] = self._find(a.tree)
                return True
        return False

    def _distances(self, q: np.ndarray) -> np.ndarray:
        """Squared robot-joint distance from ``q`` to every node (node id order)."""
        return self.index.distances(q)

    def _roots(self) -> np.ndarray:
        """The root tree of every node (node id order)."""
        tree_root = np.array([self._find(t) for t in range(len(self.parent))], dtype=int)
        return tree_root[self._node_tree[:len(self.nodes)]]

    def _connect(self, new_nodes: list[Node], k: int = 4) -> None:
        for a in new_nodes:
            roots = self._roots()
            distances = self._distances(a.q)
            own = self._find(a.tree)
            candidates = self.index.candidates(a.id)
            for root in sorted(set(roots.tolist()) - {own}):
                if self._find(a.tree) == root:
                    continue
                ids = np.flatnonzero((roots == root) & candidates)
                order = ids[np.argsort(distances[ids], kind="stable")[:k]]  # ties: smaller id first
                for b in (self.nodes[i] for i in order.tolist()):
                    tried: set[str] = set()
                    if self._try_connect(a, b, tried):
                        break
                    # b -> a along the reverse of a transition tried a -> b is the same path on the
                    # same leaf (a loop is its own reverse): refused already
                    skip = {self._reverse[t] for t in tried if t in self._reverse}
                    if self._try_connect(b, a, skip=skip):
                        break

    def tree_report(self) -> list[dict]:
        """Per tree grown (0: from the initial configuration, then one per goal configuration):
        its nodes and the states they reached; a goal tree that never left its root is flagged,
        since it usually means the goal placement is out of the grippers' reach or blocked."""
        report = []
        for tree in range(len(self.parent)):
            members = [n for n in self.nodes if n.tree == tree]
            states = sorted({n.states[0] for n in members})
            entry = {"tree": tree,
                     "from": "initial configuration" if tree == 0 else "goal configuration",
                     "nodes": len(members), "states": states}
            if tree > 0 and len(members) <= 1:
                entry["hint"] = ("this goal tree never left the goal configuration: every move out "
                                 "of it failed (see the transitions out of the goal state above); "
                                 "the goal placement may be out of the grippers' reach or blocked")
            report.append(entry)
        return report

    def leaves_never_joined(self) -> list[dict]:
        """States that several trees reached, each only on leaves no other tree reached: per state,
        the trees and how many placement leaves (placed objects' positions, to the mm) each holds.
        Trees that meet in a state on different leaves cannot connect there (a connection stays on
        one leaf): the search needs a move that sets an object down on another tree's leaf."""
        by_state: dict[str, dict[int, set]] = {}
        for node in self.nodes:
            by_state.setdefault(node.states[0], {}).setdefault(self._find(node.tree), set()).add(
                self.index.placement_keys(node.id))
        out = []
        for state, trees in by_state.items():
            if len(trees) < 2:
                continue
            shared = set.intersection(*trees.values())
            if not shared:
                out.append({"state": state, "leaves_per_tree": {str(t): len(v) for t, v in sorted(trees.items())}})
        return out

    # ---------------------------------------------------------------- main loop

    def solve(self) -> PlanResult:
        start_time = time.perf_counter()
        graph = self.graph
        if self.start_q is None:
            q_init = self._project_on_state(self.world.initial_configuration(), graph.initial_state,
                                            "initial")
        else:
            q_init = self._project_on_state(self.start_q, self.start_state, "start")
        root = self._add_node(q_init, self.start_state, 0)
        self.parent.append(0)
        goal_roots = []
        for q in self._goal_configurations(q_init):
            tree = len(self.parent)
            self.parent.append(tree)
            goal_roots.append(self._add_node(q, graph.goal_states[0], tree))
        self._connect([root])
        solution = self._solution(root, goal_roots)
        while solution is None:
            if self.stats.iterations >= self.max_iterations:
                return self._failure(f"no path after {self.max_iterations} iterations",
                                     start_time, "iterations")
            if time.perf_counter() - start_time > self.timeout_s:
                return self._failure(f"stopped by the timeout of {self.timeout_s:g} s after "
                                     f"{self.stats.iterations} iterations, no path found (a run "
                                     "stopped by the wall clock is not reproducible by its seed: "
                                     "--max-iterations N is)", start_time, "timeout")
            self.stats.iterations += 1
            if self.progress is not None:
                self.progress(self.stats)
            q_rand = self.world.random_configuration(self.rng)
            created = []
            roots = self._roots()
            for tree in sorted(set(roots.tolist())):
                node = self._nearest(tree, q_rand)
                if node is None:
                    continue
                moves = [m for s in node.states for m in self._moves.get(s, [])]
                if not moves:
                    continue
                weights = np.array([w for _, w in moves])
                move = moves[int(self.rng.choice(len(moves), p=weights / weights.sum()))][0]
                created += self._extend(node, move, q_rand)
            if created:
                self._connect(created)
                solution = self._solution(root, goal_roots)
        self.stats.collision_checks = self.validator.checks
        pieces = self._pieces(solution)
        return PlanResult(True, pieces, self.stats, q_init, time.perf_counter() - start_time)

    def _nearest(self, tree: int, q_rand: np.ndarray) -> Node | None:
        roots = self._roots()
        ids = np.flatnonzero((roots == tree) & self._node_movable[:len(self.nodes)])
        if not len(ids):
            return None
        return self.nodes[int(ids[np.argmin(self._distances(q_rand)[ids])])]  # ties: smaller id

    def _failure(self, why: str, start_time: float, stopped_by: str) -> PlanResult:
        self.stats.collision_checks = self.validator.checks
        self.stats.stopped_by = stopped_by
        return PlanResult(False, [], self.stats, None, time.perf_counter() - start_time, why,
                          stopped_by)

    def _solution(self, root: Node, goal_roots: list[Node]) -> list[tuple[int, int]] | None:
        """The roadmap path from ``root`` to the nearest goal node (fewest edges, breadth first), as
        :meth:`_edge_path` gives it: ``[(edge index, node id it is walked from)]``; None while the
        initial tree reaches no goal (a goal tree's root, or a node :meth:`_is_goal` accepts)."""
        init_tree = self._find(root.tree)
        targets = {g.id for g in goal_roots if self._find(g.tree) == init_tree}
        targets |= {i for i in self._goal_nodes if self._find(self.nodes[i].tree) == init_tree}
        if not targets:
            return None
        previous = {root.id: None}
        frontier = [root.id]
        while frontier:
            next_frontier = []
            for node_id in frontier:
                if node_id in targets:
                    return self._edge_path(previous, node_id)
                for edge_index in self.adjacency[node_id]:
                    edge = self.edges[edge_index]
                    other = edge.target if edge.source == node_id else edge.source
                    if other not in previous:
                        previous[other] = (node_id, edge_index)
                        next_frontier.append(other)
            frontier = next_frontier
        return None

    def _edge_path(self, previous, end: int) -> list[tuple[int, int]]:
        """[(edge index, from node id)] from the root to ``end``."""
        out = []
        node = end
        while previous[node] is not None:
            parent, edge_index = previous[node]
            out.append((edge_index, parent))
            node = parent
        return list(reversed(out))

    def _pieces(self, solution: list[tuple[int, int]]) -> list[Piece]:
        pieces = []
        for edge_index, from_node in solution:
            edge = self.edges[edge_index]
            piece = Piece(edge.transition, edge.path.qs, edge.path.s)
            if edge.source != from_node:
                reverse = self._reverse.get(edge.transition)
                if reverse is None:
                    raise PlanningError(f"transition `{edge.transition}` has no reverse; "
                                        "cannot use it backwards")
                piece = piece.reversed(reverse)
            pieces.append(piece)
        return pieces

