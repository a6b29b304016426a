"""Planner statistics in HPP's spirit: per transition, extensions tried and why they failed."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

REASONS = ("projection", "target-collision", "path-projection", "discontinuity", "collision")


@dataclass
class TransitionStats:
    tried: int = 0
    succeeded: int = 0
    failures: Counter = field(default_factory=Counter)
    colliding_pairs: Counter = field(default_factory=Counter)

    def to_json(self) -> dict:
        return {"tried": self.tried, "succeeded": self.succeeded,
                "failures": {k: self.failures[k] for k in sorted(self.failures)},
                "colliding_pairs": {" | ".join(k): v for k, v in sorted(self.colliding_pairs.items(),
                                                                         key=lambda kv: (-kv[1], kv[0]))[:5]}}


@dataclass
class PlannerStats:
    iterations: int = 0
    nodes: int = 0
    connections_tried: int = 0
    connections_made: int = 0
    projections: int = 0
    collision_checks: int = 0
    time_projection_s: float = 0.0
    time_collision_s: float = 0.0
    transitions: dict[str, TransitionStats] = field(default_factory=dict)
    reached_states: set[str] = field(default_factory=set)
    #: the budget the search ran under (``timeout_s`` None: iterations only) and what ended it
    max_iterations: int | None = None
    timeout_s: float | None = None
    stopped_by: str = "goal"

    def transition(self, name: str) -> TransitionStats:
        if name not in self.transitions:
            self.transitions[name] = TransitionStats()
        return self.transitions[name]

    def failure(self, name: str, reason: str, pairs=None) -> None:
        stats = self.transition(name)
        stats.failures[reason] += 1
        if pairs:
            for pair in pairs:
                stats.colliding_pairs[tuple(pair)] += 1

    def to_json(self, with_times: bool = False) -> dict:
        """Deterministic counters (and wall-clock shares only if ``with_times``: not for the plan file)."""
        out = {
            "iterations": self.iterations,
            "nodes": self.nodes,
            "connections_tried": self.connections_tried,
            "connections_made": self.connections_made,
            "projections": self.projections,
            "collision_checks": self.collision_checks,
            "reached_states": sorted(self.reached_states),
            "max_iterations": self.max_iterations,
            "timeout_s": self.timeout_s,
            "stopped_by": self.stopped_by,
            "transitions": {name: self.transitions[name].to_json() for name in sorted(self.transitions)},
        }
        if with_times:
            out["time_projection_s"] = self.time_projection_s
            out["time_collision_s"] = self.time_collision_s
        return out

    def report(self, all_states: list[str]) -> str:
        """Human-readable failure report: per-transition counts and the states never reached."""
        lines = [(f"{self.iterations} iterations, {self.nodes} nodes, {self.connections_made}/"
                 f"{self.connections_tried} connections")]
        lines.append("per transition: tried / succeeded, failures by reason (most frequent colliding pairs):")
        for name in sorted(self.transitions):
            t = self.transitions[name]
            reasons = ", ".join(f"{k} {v}" for k, v in sorted(t.failures.items())) or "-"
            pairs = "; ".join(f"{a} / {b} ×{n}" for (a, b), n in
                              sorted(t.colliding_pairs.items(), key=lambda kv: (-kv[1], kv[0]))[:3])
            lines.append(f"  {name}: {t.tried} / {t.succeeded}; {reasons}" + (f" ({pairs})" if pairs else ""))
        never = [s for s in all_states if s not in self.reached_states]
        if never:
            lines.append("states never reached: " + ", ".join(f"`{s}`" for s in never))
        return "\n".join(lines)
