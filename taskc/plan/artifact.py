"""The plan file (``taskc-plan`` version 1): write atomically, read with refusal of anything else.

Layout (schema: ``schemas/taskc-plan.schema.json``; prose: ``docs/planning.md``)::

    {"format": "taskc-plan", "version": 1,
     "spec": {"path": <relative to the plan file>, "sha256": <of the spec file>},
     "graph_hash": ..., "seed": ..., "q_names": [...], "v_names": [...],
     "settings": {...planner settings used...},
     "segments": [{"index", "transition", "kind", "source_state", "target_state",
                   "t_start", "t_end", "duration_s", "pieces": [[i0, i1], ...],
                   "times": [...], "q": [[nq]...], "v": [[nv]...]}],
     "junctions": [{"t", "state", "q"}],
     "stats": {...}, "metrics": {...}}

Every float is rounded to 12 significant decimals and the file holds no time
stamp or wall-clock duration, so one spec and one seed give the same bytes;
wall-clock times go to the sidecar ``<plan>.timing.json`` (``timing`` key).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from pathlib import Path

import numpy as np

from taskc.artifacts import check_format, write_atomically
from taskc.errors import ArtifactError

FORMAT = "taskc-plan"
VERSION = 1
DIGITS = 12
REQUIRED = ("format", "version", "spec", "graph_hash", "seed", "q_names", "segments", "junctions", "stats")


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


def dumps(plan: dict) -> str:
    return json.dumps(rounded(plan), indent=None, separators=(",", ":"), sort_keys=False) + "\n"


def timing_path(plan_path: str | Path) -> Path:
    plan_path = Path(plan_path)
    stem = plan_path.name.removesuffix(".json")
    return plan_path.with_name(stem + ".timing.json")


def write_plan(path: str | Path, plan: dict, timing: dict | None = None) -> Path:
    """Write ``plan`` (byte-deterministic) and, if given, ``timing`` to the sidecar file."""
    out = write_atomically(path, dumps(plan))
    if timing is not None:
        write_atomically(timing_path(path), json.dumps({"format": "taskc-plan-timing", "version": VERSION,
                                                        "timing": timing}, indent=2) + "\n")
    return out


def _refuse_non_finite(path: Path, text: str):
    """A ``json.loads`` hook refusing ``NaN`` / ``Infinity``: taskc never writes them, so the file is corrupted."""

    def refuse(constant: str):
        match = re.search(rf"(?<![\w\"]){re.escape(constant)}(?![\w\"])", text)
        offset = match.start() if match else 0
        line = text.count("\n", 0, offset) + 1
        column = offset - (text.rfind("\n", 0, offset) + 1) + 1
        raise ArtifactError(f"{path}:{line}:{column}: non-finite number `{constant}` in the plan file (taskc "
                            f"never writes one: the file is corrupted); re-run `taskc plan`")

    return refuse


def read_plan(path: str | Path) -> dict:
    """Load and structurally validate a plan file; :class:`ArtifactError` says what is wrong."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ArtifactError(f"{path}: no such plan file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ArtifactError(f"{path}: unreadable ({error})") from None
    try:
        plan = json.loads(text, parse_constant=_refuse_non_finite(path, text))
    except json.JSONDecodeError as error:
        raise ArtifactError(f"{path}: not JSON, truncated or corrupted ({error.msg} at line {error.lineno} "
                            f"column {error.colno}); re-run `taskc plan`") from None
    check_format(plan, path, FORMAT, VERSION, "plan file", "re-run `taskc plan` with this version")
    missing = [key for key in REQUIRED if key not in plan]
    if missing:
        raise ArtifactError(f"{path}: plan file lacks {', '.join(missing)} (corrupted?)")
    nq, nv = len(plan["q_names"]), len(plan.get("v_names", [])) or None
    for i, segment in enumerate(plan["segments"]):
        for key in ("transition", "kind", "times", "q", "v", "t_start", "t_end"):
            if key not in segment:
                raise ArtifactError(f"{path}: segment {i} lacks `{key}` (corrupted?)")
        n = len(segment["times"])
        if len(segment["q"]) != n or len(segment["v"]) != n or n == 0:
            raise ArtifactError(f"{path}: segment {i} has {n} times, {len(segment['q'])} q rows, "
                                f"{len(segment['v'])} v rows (corrupted?)")
        if any(len(row) != nq for row in segment["q"]) or (nv and any(len(row) != nv for row in segment["v"])):
            raise ArtifactError(f"{path}: segment {i} has rows of the wrong width (nq {nq}, nv {nv})")
    return plan


def spec_reference(spec_path: str | Path, plan_path: str | Path) -> dict:
    spec_path = Path(spec_path).resolve()
    base = Path(plan_path).resolve().parent
    try:
        relative = os.path.relpath(spec_path, base)
    except ValueError:
        relative = str(spec_path)
    return {"path": relative, "sha256": file_sha256(spec_path)}


def resolve_spec(plan: dict, plan_path: str | Path) -> Path:
    """The spec file a plan was made from (relative to the plan file); checks its hash."""
    reference = plan["spec"]
    path = Path(reference["path"])
    if not path.is_absolute():
        path = (Path(plan_path).resolve().parent / path).resolve()
    if not path.is_file():
        raise ArtifactError(f"{plan_path}: its spec {reference['path']} is not found (looked at {path})")
    if file_sha256(path) != reference.get("sha256"):
        raise ArtifactError(f"{plan_path}: the spec {path} changed since the plan was made (sha256 differs); "
                            "re-run `taskc plan`")
    return path
