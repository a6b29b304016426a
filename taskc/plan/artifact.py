"""The plan file (``taskc-plan`` version 1): its types, its one writer and its one reader.

Layout (schema ``schemas/taskc-plan.schema.json``, generated from :class:`Plan`;
prose: ``docs/planning.md``)::

    {"format": "taskc-plan", "version": 1,
     "spec": {"path": <relative to the plan file>, "sha256": <of the spec file>},
     "graph_hash": ..., "seed": ..., ["start": {"state", "q"},] "q_names": [...], "v_names": [...],
     "settings": {...planner settings used...}, "limits": {"velocity", "acceleration"},
     "segments": [{"index", "transition", "kind", "source_state", "target_state",
                   "containing_state", "t_start", "t_end", "duration_s",
                   "pieces": [[i0, i1], ...], "times": [...], "q": [[nq]...], "v": [[nv]...]}],
     "junctions": [{"t", "state", "q"}],
     "stats": {...}, "metrics": {...}}

``start`` is written only for a plan that starts elsewhere than the spec's initial
placements (a replan from a configuration estimated during a run, ``taskc run --recover``).

Every float is rounded to 12 significant decimals and the file holds no time
stamp or wall-clock duration, so one spec and one seed give the same bytes;
wall-clock times go to the sidecar ``<plan>.timing.json`` (``timing`` key).
Configurations ``q`` are in the world's layout (``q_names``: robot joints, then a
free-flyer ``x y z qx qy qz qw`` per object, in the world frame), velocities ``v``
in its tangent layout (``v_names``); times in seconds from the plan's start.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from taskc.artifact_model import (
    ArtifactModel,
    IntPair,
    Matrix,
    Vector,
    parse_artifact,
    schema_text_of,
)
from taskc.artifacts import check_format, read_json_artifact, write_atomically
from taskc.errors import ArtifactError
from taskc.graph.graph import TRANSITION_KINDS

FORMAT = "taskc-plan"
VERSION = 1
DIGITS = 12
SCHEMA_FILENAME = "taskc-plan.schema.json"
REMEDY = "re-run `taskc plan`"

TransitionKind = Literal[TRANSITION_KINDS]  # type: ignore[valid-type]


class SpecReference(ArtifactModel):
    """The spec a plan was made from: its path relative to the plan file, and its sha256."""

    path: str
    sha256: str


class JointLimits(ArtifactModel):
    """Velocity and acceleration bounds per tangent coordinate (``v_names``) used for timing; null: none."""

    velocity: list[float | None]
    acceleration: list[float | None]


class TransitionCounts(ArtifactModel):
    tried: int
    succeeded: int
    failures: dict[str, int]
    colliding_pairs: dict[str, int]


class PlanStats(ArtifactModel):
    """The search's deterministic counters (wall-clock times are in the sidecar)."""

    iterations: int
    nodes: int
    connections_tried: int
    connections_made: int
    projections: int
    collision_checks: int
    reached_states: list[str]
    max_iterations: int | None = Field(default=None, description="the search's iteration budget")
    timeout_s: float | None = Field(default=None, description="its wall-clock budget (s); null: "
                                    "iterations only, the plan is reproducible from seed and budget")
    stopped_by: Literal["goal", "iterations", "timeout"] = Field(
        default="goal", description="what ended the search (a plan file: the goal)")
    transitions: dict[str, TransitionCounts]


class PlanMetrics(ArtifactModel):
    """Lengths of the final path (after shortcut) and its duration.

    ``duration_s``: as timed (chains of pieces without a required stop timed as one
    trajectory); ``rest_to_rest_duration_s``: the same path with every piece timed rest to
    rest under the same limits; ``chains``: chains of several pieces, ``chains_rest_to_rest``
    those left rest to rest (no valid or faster trajectory found); ``detours_removed``: cycles
    through other states cut before the shortcut (:mod:`taskc.plan.detours`);
    ``transports_straightened``: transports carried along a Cartesian line (:mod:`taskc.plan.straighten`).
    """

    arm_path_length_rad: float
    tcp_path_length_m: float
    object_path_length_m: dict[str, float]
    raw_arm_path_length_rad: float
    shortcut_merges: int
    duration_s: float
    rest_to_rest_duration_s: float = 0.0
    chains: int = 0
    chains_rest_to_rest: int = 0
    detours_removed: int = 0
    transports_straightened: int = 0


class PlanSegment(ArtifactModel):
    """The timed path along one transition of the graph.

    ``times`` are absolute (plan start = 0), ``q[k]`` / ``v[k]`` the configuration and
    velocity at ``times[k]``; ``pieces`` the sample index ranges of the straight pieces
    the planner joined (each timed rest to rest).
    """

    index: int
    transition: str
    kind: TransitionKind
    source_state: str
    target_state: str
    containing_state: str
    t_start: float
    t_end: float
    duration_s: float
    pieces: list[IntPair]
    times: Vector
    q: Matrix
    v: Matrix

    @model_validator(mode="after")
    def _rows_match_times(self) -> PlanSegment:
        n = len(self.times)
        if n == 0 or len(self.q) != n or len(self.v) != n:
            raise ValueError(f"{n} times, {len(self.q)} q rows and {len(self.v)} v rows (must be equal, >= 1)")
        return self


class Junction(ArtifactModel):
    """Where two segments meet (and the start): time, the graph state the configuration lies in."""

    t: float
    state: str
    q: Vector


class PlanStart(ArtifactModel):
    """Where a plan starts when not at the spec's initial placements: the graph state and the
    configuration (world layout) the planner was given, as projected on that state."""

    state: str
    q: Vector


class Plan(ArtifactModel):
    """A plan file. Build one with the planner; read one with :func:`read_plan`."""

    format: Literal["taskc-plan"] = FORMAT
    version: Literal[1] = VERSION
    spec: SpecReference
    graph_hash: str
    seed: int
    start: PlanStart | None = Field(default=None, description="Present when the plan starts elsewhere "
                                    "than the spec's initial placements (a replan during a run).")
    q_names: list[str]
    v_names: list[str]
    settings: dict[str, Any] = Field(description="the spec's planner settings used")
    limits: JointLimits | None = None
    segments: list[PlanSegment]
    junctions: list[Junction]
    stats: PlanStats
    metrics: PlanMetrics | None = None

    @model_validator(mode="after")
    def _rows_have_the_layout_width(self) -> Plan:
        nq, nv = len(self.q_names), len(self.v_names)
        for segment in self.segments:
            if segment.q.shape[1] != nq or segment.v.shape[1] != nv:
                raise ValueError(f"segment {segment.index} has rows of width {segment.q.shape[1]} (q) and "
                                 f"{segment.v.shape[1]} (v); q_names has {nq}, v_names {nv}")
        if self.start is not None and len(self.start.q) != nq:
            raise ValueError(f"the start configuration has {len(self.start.q)} values, nq is {nq}")
        for k, junction in enumerate(self.junctions):
            if len(junction.q) != nq:
                raise ValueError(f"junction {k} has a configuration of {len(junction.q)} values, nq is {nq}")
        return self

    @property
    def duration_s(self) -> float:
        return self.segments[-1].t_end if self.segments else 0.0

    def samples(self) -> tuple[np.ndarray, np.ndarray]:
        """Every sample of the plan in time order, junction samples once: ``(times, qs)``."""
        times: list[float] = []
        qs: list[np.ndarray] = []
        for segment in self.segments:
            for t, q in zip(segment.times, segment.q, strict=False):
                if times and t <= times[-1]:
                    continue
                times.append(float(t))
                qs.append(q)
        return np.asarray(times), np.asarray(qs)

    def content_sha256(self) -> str:
        """sha256 of the plan's canonical bytes (what :func:`write_plan` writes)."""
        return hashlib.sha256(dumps(self).encode()).hexdigest()


def rounded(value):
    """Deep copy of ``value`` with floats rounded to :data:`DIGITS` decimals (numpy converted)."""
    if isinstance(value, dict):
        return {str(k): rounded(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [rounded(v) for v in value]
    if isinstance(value, np.ndarray):
        return rounded(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        x = round(float(value), DIGITS)
        return 0.0 if x == 0 else x
    return value


def file_sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def dumps(plan: Plan) -> str:
    """The canonical text of ``plan``: compact JSON, floats rounded, fields in declaration order."""
    absent = {name for name in ("start", "metrics") if getattr(plan, name) is None}
    document = plan.model_dump(mode="python", exclude=absent or None)
    return json.dumps(rounded(document), indent=None, separators=(",", ":"), sort_keys=False) + "\n"


def timing_path(plan_path: str | Path) -> Path:
    plan_path = Path(plan_path)
    stem = plan_path.name.removesuffix(".json")
    return plan_path.with_name(stem + ".timing.json")


def write_plan(path: str | Path, plan: Plan, timing: dict | None = None) -> Path:
    """Write ``plan`` (byte-deterministic) and, if given, ``timing`` to the sidecar file, both atomically."""
    out = write_atomically(path, dumps(plan))
    if timing is not None:
        write_atomically(timing_path(path), json.dumps({"format": "taskc-plan-timing", "version": VERSION,
                                                        "timing": timing}, indent=2) + "\n")
    return out


def read_plan(path: str | Path) -> Plan:
    """Load and validate a plan file; :class:`ArtifactError` names the file and what is wrong."""
    path = Path(path)
    if path.is_dir():
        what = "a bundle" if (path / "manifest.json").is_file() else "a directory"
        raise ArtifactError(f"{path} is {what}, not a plan file: give the .json that `taskc plan` wrote")
    document = read_json_artifact(path, "plan file", REMEDY)
    check_format(document, path, FORMAT, VERSION, "plan file", "re-run `taskc plan` with this version")
    return parse_artifact(Plan, document, path, "plan file", f"{REMEDY} (the file is corrupted?)")


def plan_schema_text() -> str:
    """The JSON Schema of plan files, as ``taskc schema`` writes it."""
    return schema_text_of(Plan, "taskc plan file")


def spec_reference(spec_path: str | Path, plan_path: str | Path) -> SpecReference:
    spec_path = Path(spec_path).resolve()
    base = Path(plan_path).resolve().parent
    try:
        relative = os.path.relpath(spec_path, base)
    except ValueError:
        relative = str(spec_path)
    return SpecReference(path=relative, sha256=file_sha256(spec_path))


def resolve_spec(plan: Plan, plan_path: str | Path) -> Path:
    """The spec file a plan was made from (relative to the plan file); checks its hash."""
    reference = plan.spec
    path = Path(reference.path)
    if not path.is_absolute():
        path = (Path(plan_path).resolve().parent / path).resolve()
    if not path.is_file():
        raise ArtifactError(f"{plan_path}: its spec {reference.path} is not found (looked at {path})")
    if file_sha256(path) != reference.sha256:
        raise ArtifactError(f"{plan_path}: the spec {path} changed since the plan was made (sha256 differs); "
                            "re-run `taskc plan`")
    return path
