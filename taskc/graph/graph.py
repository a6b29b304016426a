"""The constraint graph: states, transitions, their constraints; JSON export and hash.

See ``docs/graph.md`` for the semantics; :mod:`taskc.graph.builder` builds it.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field

import numpy as np

from taskc.graph.constraints import Constraint, update_kinematics

GRAPH_FORMAT = "taskc-graph"
GRAPH_VERSION = 1

STATE_KINDS = ("grasp-state", "pregrasp", "intersec", "preplace")
TRANSITION_KINDS = ("grasp", "release", "lift", "put", "loop", "other")


@dataclass(eq=False)
class State:
    """A state of the graph: a set of grasps (plus, for a waypoint, the grasp being made).

    ``kind`` is ``"grasp-state"`` for a set of grasps, or the waypoint kind
    ``"pregrasp"``, ``"intersec"`` (grasp-placement: grasped and still placed),
    ``"preplace"``. ``grasps`` are the (gripper, handle) pairs in force (for a
    pregrasp waypoint: those of the state it leaves; for intersec/preplace: those
    of the state it leads to). ``placed`` lists the objects in placement (for a
    preplace waypoint, the lifted object is in ``preplaced`` instead).
    """

    name: str
    kind: str
    grasps: tuple[tuple[str, str], ...]
    constraints: list[Constraint]
    abbrev: str = ""
    placed: tuple[str, ...] = ()
    preplaced: tuple[str, ...] = ()
    approach: tuple[str, str] | None = None  # waypoint: the (gripper, handle) of the grasp being made
    between: tuple[str, str] | None = None  # waypoint: (state without the grasp, state with it)

    @property
    def is_waypoint(self) -> bool:
        return self.kind != "grasp-state"

    @property
    def dim(self) -> int:
        return sum(c.dim for c in self.constraints)

    def residual(self, q: np.ndarray) -> float:
        if not self.constraints:
            return 0.0
        return float(np.linalg.norm(np.concatenate([c.error(q) for c in self.constraints])))

    def satisfied(self, q: np.ndarray, threshold: float = 1e-4) -> bool:
        """True when the stacked error of the state's constraints at ``q`` is below ``threshold``."""
        return self.residual(q) < threshold

    def to_json(self) -> dict:
        out = {
            "name": self.name,
            "kind": self.kind,
            "grasps": [list(g) for g in self.grasps],
            "abbrev": self.abbrev,
            "constraints": [c.name for c in self.constraints],
            "placed": list(self.placed),
            "preplaced": list(self.preplaced),
        }
        if self.approach is not None:
            out["approach"] = list(self.approach)
            out["between"] = list(self.between)
        return out


@dataclass(eq=False)
class Transition:
    """An elementary transition (edge) of the graph.

    A path along it stays in ``containing_state`` (its constraints, ``path_constraints``)
    and on one leaf: the ``leaf_constraints`` keep the right-hand side they have at
    the path's start (:meth:`leaf_of`). ``weight`` 0 means never picked to explore
    (loops), but usable to connect. ``short`` as HPP's: the edge leaves a waypoint
    state (its paths are short approach/lift moves). ``chain`` names the whole
    HPP waypoint edge it belongs to (``None`` for loops).
    """

    name: str
    kind: str
    source: str
    target: str
    weight: float
    containing_state: str
    path_constraints: list[Constraint]
    leaf_constraints: list[Constraint]
    short: bool = False
    chain: str | None = None

    @property
    def leaf_dim(self) -> int:
        return sum(c.dim for c in self.leaf_constraints)

    def leaf_of(self, q: np.ndarray) -> np.ndarray:
        """The leaf parameters at ``q``: the right-hand sides of the leaf constraints, concatenated."""
        if not self.leaf_constraints:
            return np.zeros(0)
        return np.concatenate([c.rhs_of(q) for c in self.leaf_constraints])

    def split_leaf(self, rhs: np.ndarray) -> list[tuple[Constraint, np.ndarray]]:
        """``(leaf constraint, its rhs)`` pairs from a concatenated ``rhs`` (as :meth:`leaf_of` gives)."""
        out, start = [], 0
        for c in self.leaf_constraints:
            out.append((c, np.asarray(rhs[start:start + c.dim], dtype=float)))
            start += c.dim
        return out

    def constraints_with_rhs(self, rhs: np.ndarray) -> list[tuple[Constraint, np.ndarray | None]]:
        """Everything a configuration on this transition's leaf ``rhs`` satisfies (for the projector)."""
        return [(c, None) for c in self.path_constraints] + self.split_leaf(rhs)

    def to_json(self) -> dict:
        return {
            "name": self.name,
            "kind": self.kind,
            "source": self.source,
            "target": self.target,
            "weight": self.weight,
            "containing_state": self.containing_state,
            "path_constraints": [c.name for c in self.path_constraints],
            "leaf_constraints": [c.name for c in self.leaf_constraints],
            "short": self.short,
            "chain": self.chain,
        }


@dataclass
class PrunedState:
    name: str
    kind: str
    reason: str  # "collision" (gripper bodies always hit the object) or "no-configuration"
    detail: str
    tries: int

    def to_json(self) -> dict:
        return {"state": self.name, "kind": self.kind, "reason": self.reason, "detail": self.detail,
                "tries": self.tries}


@dataclass(eq=False)
class ConstraintGraph:
    """States, transitions and constraints of a world (see module and ``docs/graph.md``)."""

    world: object
    states: dict[str, State]
    transitions: dict[str, Transition]
    constraints: dict[str, Constraint]
    chains: dict[str, list[str]] = field(default_factory=dict)
    initial_state: str | None = None
    goal_states: list[str] = field(default_factory=list)
    pruned: list[PrunedState] = field(default_factory=list)
    tries: dict[str, int] = field(default_factory=dict)  # kept state -> tries to find a configuration
    sample_configurations: dict[str, np.ndarray] = field(default_factory=dict)
    threshold: float = 1e-4
    settings: dict = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)

    # ---------------------------------------------------------------- queries

    def transitions_from(self, state_name: str) -> list[Transition]:
        """Transitions leaving ``state_name``, in graph order (loops included)."""
        return [t for t in self.transitions.values() if t.source == state_name]

    def transitions_to(self, state_name: str) -> list[Transition]:
        return [t for t in self.transitions.values() if t.target == state_name]

    def state_errors(self, q: np.ndarray) -> dict[str, float]:
        """Residual of every state at ``q`` (each constraint is evaluated once)."""
        model = self.world.model
        data = model.createData()
        update_kinematics(model, data, q)
        errors = {}
        for name, c in self.constraints.items():
            if c.is_leaf:
                continue
            errors[name] = c.compute(data)[0]
        out = {}
        for state in self.states.values():
            if not state.constraints:
                out[state.name] = 0.0
            else:
                out[state.name] = float(np.sqrt(sum(float(errors[c.name] @ errors[c.name])
                                                    for c in state.constraints)))
        return out

    def state_of(self, q: np.ndarray, threshold: float | None = None, grasp_states_only: bool = False) -> State:
        """The most specific state whose constraints ``q`` satisfies within ``threshold``.

        Most specific = the satisfied state with the most constraint rows, so a
        waypoint is preferred over the grasp state it is attached to (an intersec
        configuration also satisfies both its neighbour grasp states), as HPP's
        state selector, which tries waypoint states first. Ties: graph order.
        Raises :class:`~taskc.errors.GraphError` when no state is satisfied.
        """
        from taskc.errors import GraphError

        threshold = self.threshold if threshold is None else threshold
        errors = self.state_errors(q)
        best = None
        for state in self.states.values():
            if grasp_states_only and state.is_waypoint:
                continue
            if errors[state.name] < threshold and (best is None or state.dim > best.dim):
                best = state
        if best is None:
            closest = min(errors, key=errors.get)
            raise GraphError(f"configuration in no state (threshold {threshold:g}); closest is "
                             f"`{closest}` with error {errors[closest]:.3g}")
        return best

    def reachable_from(self, state_name: str) -> set[str]:
        seen, todo = {state_name}, [state_name]
        while todo:
            current = todo.pop()
            for t in self.transitions_from(current):
                if t.target not in seen:
                    seen.add(t.target)
                    todo.append(t.target)
        return seen

    def counts(self) -> dict:
        states: dict[str, int] = {}
        for s in self.states.values():
            states[s.kind] = states.get(s.kind, 0) + 1
        transitions: dict[str, int] = {}
        for t in self.transitions.values():
            transitions[t.kind] = transitions.get(t.kind, 0) + 1
        return {"states": states, "transitions": transitions}

    # ---------------------------------------------------------------- export

    def to_json(self) -> dict:
        """The graph as JSON data (schema ``schemas/taskc-graph.schema.json``), with its ``hash``."""
        body = self._body()
        body["hash"] = self._hash_of(body)
        body["timings_s"] = {k: round(v, 6) for k, v in self.timings.items()}
        return body

    def _body(self) -> dict:
        world = self.world
        return {
            "format": GRAPH_FORMAT,
            "version": GRAPH_VERSION,
            "spec": {"name": world.spec.name, "file": str(world.spec_path)},
            "settings": dict(self.settings),
            "grippers": list(world.grippers),
            "handles": list(world.handles),
            "objects": list(world.objects),
            "initial_state": self.initial_state,
            "goal_states": list(self.goal_states),
            "states": [s.to_json() | ({"tries": self.tries[s.name]} if s.name in self.tries else {})
                       for s in self.states.values()],
            "transitions": [t.to_json() for t in self.transitions.values()],
            "chains": {k: list(v) for k, v in self.chains.items()},
            "constraints": [c.to_json() for c in self.constraints.values()],
            "pruned": [p.to_json() for p in self.pruned],
            "counts": self.counts(),
        }

    @staticmethod
    def _hash_of(body: dict) -> str:
        canonical = dict(body)
        canonical["spec"] = {"name": body["spec"]["name"]}  # the file's location does not change the graph
        text = json.dumps(canonical, sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode()).hexdigest()

    @property
    def hash(self) -> str:
        """sha256 of the canonical JSON (sorted keys, no timings, no file path): stable across runs."""
        return self._hash_of(self._body())

    def summary_json(self) -> dict:
        """What ``taskc graph --json`` prints: states, transitions, pruned (and a few totals)."""
        return {
            "ok": True,
            "spec": self.world.spec.name,
            "hash": self.hash,
            "initial_state": self.initial_state,
            "goal_states": list(self.goal_states),
            "states": [{"name": s.name, "kind": s.kind, "grasps": [list(g) for g in s.grasps],
                        "tries": self.tries.get(s.name)} for s in self.states.values()],
            "transitions": [{"name": t.name, "kind": t.kind, "source": t.source, "target": t.target,
                             "weight": t.weight} for t in self.transitions.values()],
            "pruned": [p.to_json() for p in self.pruned],
            "counts": self.counts(),
            "timings_s": {k: round(v, 6) for k, v in self.timings.items()},
        }
