"""The run report (``taskc-run-report`` version 1): its types, its one writer and its one reader.

``taskc run`` writes two files into the run directory, both with
:func:`~taskc.artifacts.write_atomically` (a reader sees the old file or the whole new one):

* ``report.json``, the artifact (schema ``schemas/taskc-run-report.schema.json``, generated
  from :class:`RunReport`)::

      {"format": "taskc-run-report", "version": 1,
       "success": true, "failure": null | {"segment", "cause", "message"},
       "settings": {"bundle", "seed", "vision", "grasp", "no_vs", "control_rate_hz",
                    "physics_rate_hz", "camera_rates_hz", "goal_position_tolerance_m",
                    "goal_angle_tolerance_rad", "faults_file", "faults": [...]},
       "segments": [{"index", "transition", "kind", "ok", "state_reached", "t_start_s",
                     "duration_s", "planned_duration_s", "visual_servoing",
                     "task_error": null | {"position_m", "angle_rad"}}],
       "objects": [{"name", "position_error_m", "angle_error_rad"}],
       "timing": {"ticks", "simulated_s", "wall_s", "tick_p50_s", "tick_p95_s",
                  "real_time_factor"},
       "attempts": [{"index", "cause", "failed_segment", "t_start_s", "seed", "estimated_state",
                     "planning_time_s", "outcome", "failure", "segments": [...]}]}

  ``attempts`` is written only when recovery was on (``taskc run --recover``): one entry per
  replan after a recoverable failure (:mod:`taskc.run.recovery`), its segments those of its
  own plan (indexed from 0); ``segments`` are those of the first plan.

* ``report.md``, the same content for a person (:func:`report_markdown`).

Errors are final errors: ``position_error_m`` is the distance between an object's frame
origin and its goal placement's (world frame), ``angle_error_rad`` the angle of the
relative rotation ``R_goal^T R`` (in [0, pi]); a segment's ``task_error`` is the same pair
for the relative pose its own task regulates, at the segment's end. ``null`` errors mean
no finite value exists (the simulation blew up). Times are in seconds, ``t_start_s`` from
the start of the run; ``timing`` holds wall-clock figures, every other field is a pure
function of the run's inputs. Floats are rounded to 12 decimals and keys keep their
declaration order, so one report always gives the same bytes.
"""

from __future__ import annotations

import json
import math
from enum import Enum
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BeforeValidator, ConfigDict, Field, model_validator

from taskc.artifact_model import ArtifactModel, parse_artifact, schema_text_of
from taskc.artifacts import check_format, read_json_artifact, write_atomically
from taskc.errors import ArtifactError
from taskc.graph.graph import TRANSITION_KINDS
from taskc.plan.artifact import rounded
from taskc.run.faults import Fault

FORMAT = "taskc-run-report"
VERSION = 1
SCHEMA_FILENAME = "taskc-run-report.schema.json"
REPORT_JSON = "report.json"
REPORT_MD = "report.md"
WHAT = "run report"
REMEDY = "re-run `taskc run`"

NonNegative = Annotated[float, Field(ge=0)]


class FailureCause(str, Enum):
    """Why a run stopped before the end of its last segment."""

    #: A grasped object left its gripper.
    OBJECT_DROPPED = "object_dropped"
    #: A grasp closed without the object in it, or a release left it in the gripper.
    OBJECT_LEFT_BEHIND = "object_left_behind"
    #: A task error or the joint tracking error exceeded its bound.
    ERROR_BEYOND_BOUND = "error_beyond_bound"
    #: A segment's end condition was not met within its time budget.
    TIMEOUT = "timeout"
    #: The simulated state became non-finite or exploded.
    SIMULATION_BLOWUP = "simulation_blowup"
    #: A command would have left the joint position or velocity limits.
    LIMIT_VIOLATION = "limit_violation"
    #: The estimated state was not the segment's source state when it was to start.
    ENTRY_CHECK_FAILED = "entry_check_failed"
    #: The controller's quadratic program had no solution (its hard tasks contradict).
    CONTROL_INFEASIBLE = "control_infeasible"
    #: A visual-servoing task had no measurement for longer than allowed.
    VISION_LOST = "vision_lost"
    #: Replanning (recovery) found no path.
    PLANNING_FAILED = "planning_failed"


def _cause_from_text(value: object) -> object:
    """A cause read from JSON (text) as the :class:`FailureCause` it names; strict reading
    accepts enum members only."""
    if isinstance(value, str) and not isinstance(value, FailureCause):
        try:
            return FailureCause(value)
        except ValueError:
            causes = ", ".join(cause.value for cause in FailureCause)
            raise ValueError(f"unknown failure cause {value!r} (causes: {causes})") from None
    return value


Cause = Annotated[FailureCause, BeforeValidator(_cause_from_text)]


class _ReportModel(ArtifactModel):
    """Report types: artifact models whose floats are finite (a NaN is refused when built)."""

    model_config = ConfigDict(allow_inf_nan=False)


class Failure(_ReportModel):
    """Where (plan segment index; null: outside any segment, e.g. the final placement check),
    why, and what in words."""

    segment: int | None = Field(ge=0)
    cause: Cause
    message: str = Field(min_length=1)


class PoseError(_ReportModel):
    """A relative-pose error: translation norm (m) and rotation angle (rad, in [0, pi])."""

    position_m: NonNegative
    angle_rad: Annotated[float, Field(ge=0, le=math.pi + 1e-9)]


class SegmentReport(_ReportModel):
    """One executed plan segment: what ran, whether it ended well, how long, with vision or not."""

    index: int = Field(ge=0)
    transition: str
    kind: Literal[TRANSITION_KINDS]  # type: ignore[valid-type]
    ok: bool
    state_reached: str | None = Field(description="The estimated state at the segment's end.")
    t_start_s: NonNegative
    duration_s: NonNegative
    planned_duration_s: NonNegative
    visual_servoing: bool = Field(description="A visual-servoing task ran on measurements.")
    task_error: PoseError | None = Field(description="The segment's own task error at its end.")


class ObjectReport(_ReportModel):
    """An object's final error against its goal placement (null: no finite final pose)."""

    name: str
    position_error_m: NonNegative | None
    angle_error_rad: Annotated[float, Field(ge=0, le=math.pi + 1e-9)] | None


class Timing(_ReportModel):
    """Wall-clock figures: control tick (estimation + control) percentiles, speed vs real time."""

    ticks: int = Field(ge=0)
    simulated_s: NonNegative = Field(description="Simulated time of the supervised run (s).")
    wall_s: NonNegative = Field(description="Wall-clock time of the run, loading the simulation included (s).")
    tick_p50_s: NonNegative
    tick_p95_s: NonNegative
    real_time_factor: NonNegative = Field(
        description="Simulated seconds per wall-clock second of the supervised loop (rendering included, "
                    "loading the simulation excluded).")


class RunSettings(_ReportModel):
    """What the run was asked to do: the inputs that, with the bundle, determine it."""

    bundle: str = Field(description="The bundle directory, as given.")
    seed: int = Field(ge=0)
    vision: Literal["render", "oracle"] = Field(
        description="`render`: PyBullet images + AprilTag detection; `oracle`: true poses + noise."
    )
    grasp: Literal["friction", "fixed"] = Field(
        description="`friction`: the fingers hold the object; `fixed`: a fixed constraint holds it."
    )
    no_vs: bool = Field(description="Every visual-servoing task ran in its kinematic form.")
    control_rate_hz: Annotated[float, Field(gt=0)]
    physics_rate_hz: Annotated[float, Field(gt=0)]
    camera_rates_hz: dict[str, Annotated[float, Field(gt=0)]] = Field(default_factory=dict)
    goal_position_tolerance_m: Annotated[float, Field(gt=0)]
    goal_angle_tolerance_rad: Annotated[float, Field(gt=0)]
    faults_file: str | None = None
    faults: list[Fault] = Field(default_factory=list, description="The faults injected.")


class RecoveryAttempt(_ReportModel):
    """One replan after a recoverable failure, and how its plan ran."""

    index: int = Field(ge=1)
    cause: Cause = Field(description="The failure that triggered the attempt.")
    failed_segment: int | None = Field(ge=0, description="Where it happened: a segment of the first plan "
                                       "(attempt 1) or of the previous attempt's plan.")
    t_start_s: NonNegative
    seed: int = Field(ge=0, description="The replan's seed: run seed * 1000 + index.")
    estimated_state: str | None = Field(description="The graph state the estimate was projected on.")
    planning_time_s: NonNegative | None = Field(description="Wall-clock time of the replan (s).")
    outcome: Literal["succeeded", "failed", "unrecoverable"] = Field(
        description="`succeeded`: its plan ran to the end; `failed`: it stopped on `failure`; "
                    "`unrecoverable`: no plan could be made or run (`failure` says why).")
    failure: Failure | None
    segments: list[SegmentReport] = Field(default_factory=list)


class RunReport(_ReportModel):
    """A run report: built by the runtime, written by :func:`write_report`, read by
    :func:`read_report`."""

    format: Literal["taskc-run-report"] = FORMAT
    version: Literal[1] = VERSION
    success: bool
    failure: Failure | None
    settings: RunSettings
    segments: list[SegmentReport]
    objects: list[ObjectReport]
    timing: Timing
    attempts: list[RecoveryAttempt] | None = Field(
        default=None, description="Recovery attempts (present when recovery was on).")

    @model_validator(mode="after")
    def _consistent(self) -> RunReport:
        if self.success == (self.failure is not None):
            raise ValueError("`success` must be true exactly when `failure` is null")
        indices = [segment.index for segment in self.segments]
        if indices != list(range(len(indices))):
            raise ValueError(f"segments must be indexed 0, 1, 2, ... in order, got {indices}")
        last = self.segments if not self.attempts else self.attempts[-1].segments
        if self.success and not all(segment.ok for segment in last):
            raise ValueError("a successful run has every segment `ok` (after recovery: those of its last "
                             "attempt)")
        if self.success and self.attempts and self.attempts[-1].outcome != "succeeded":
            raise ValueError("a successful run's last recovery attempt succeeded")
        names = [o.name for o in self.objects]
        if len(set(names)) != len(names):
            raise ValueError(f"objects are listed twice: {names}")
        return self


# --------------------------------------------------------------------------- writing and reading


def dumps(report: RunReport) -> str:
    """The canonical text of ``report.json``: indented JSON, floats rounded, declaration order."""
    document = report.model_dump(mode="json", exclude={"attempts"} if report.attempts is None else None)
    return json.dumps(rounded(document), indent=2, ensure_ascii=False) + "\n"


def write_report(directory: str | Path, report: RunReport) -> tuple[Path, Path]:
    """Write ``report.md`` then ``report.json`` into ``directory`` (created), each atomically."""
    directory = Path(directory)
    markdown = write_atomically(directory / REPORT_MD, report_markdown(report))
    return write_atomically(directory / REPORT_JSON, dumps(report)), markdown


def read_report(path: str | Path) -> RunReport:
    """The report in ``path`` (a ``report.json``, or the run directory holding one).

    Anything else (missing, not JSON, another format or version, a malformed field) is an
    :class:`ArtifactError` naming the file and the field.
    """
    path = Path(path)
    if path.is_dir():
        if not (path / REPORT_JSON).is_file():
            raise ArtifactError(f"{path} is not a run directory: {REPORT_JSON} is missing")
        path = path / REPORT_JSON
    document = read_json_artifact(path, WHAT, REMEDY)
    check_format(document, path, FORMAT, VERSION, WHAT, f"{REMEDY} with this version")
    return parse_artifact(RunReport, document, path, WHAT, f"{REMEDY} (the file is corrupted?)")


def report_schema_text() -> str:
    """The JSON Schema of run reports, as ``taskc schema`` writes it."""
    return schema_text_of(RunReport, "taskc run report")


# --------------------------------------------------------------------------- report.md

VISION_MODES = {
    "render": "render (PyBullet camera images, AprilTag detection)",
    "oracle": "oracle (true tag poses through the noise, latency and dropout model; no rendering)",
}
GRASP_MODES = {
    "friction": "friction (the fingers hold the object)",
    "fixed": "fixed (a fixed constraint attaches the object)",
}


def _mm(metres: float | None) -> str:
    return "—" if metres is None else f"{metres * 1000:.2f} mm"


def _deg(radians: float | None) -> str:
    return "—" if radians is None else f"{math.degrees(radians):.2f}°"


def _cell(text: str) -> str:
    """``text`` safe in a Markdown table cell (transition names hold ``|``)."""
    return text.replace("|", "\\|")


def _fault_text(fault) -> str:
    """``object_pose_error (object cube, offset_m [...], ...)``: its target first, its seed last."""
    values = fault.model_dump(mode="json", exclude={"type"}, exclude_none=True)
    order = sorted(
        values, key=lambda key: (key not in ("object", "joint", "camera", "surface"), key == "seed")
    )
    return f"`{fault.type}` (" + ", ".join(f"{key} {values[key]}" for key in order) + ")"


def _yes(flag: bool) -> str:
    return "yes" if flag else "**no**"


def _table(header: tuple[str, ...], rows: list[tuple]) -> list[str]:
    """A Markdown table: the header row, the rule, one line per row."""
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + [
        "| " + " | ".join(str(cell) for cell in row) + " |" for row in rows
    ]


def _settings_rows(settings: RunSettings) -> list[tuple]:
    rates = f"{settings.control_rate_hz:g} Hz / {settings.physics_rate_hz:g} Hz"
    tolerance = (
        f"{_mm(settings.goal_position_tolerance_m)}, {_deg(settings.goal_angle_tolerance_rad)}"
    )
    source = f" (`{_cell(settings.faults_file)}`)" if settings.faults_file else ""
    faults = "; ".join(_cell(_fault_text(fault)) for fault in settings.faults) or "none"
    return [
        ("bundle", f"`{_cell(settings.bundle)}`"),
        ("seed", settings.seed),
        ("vision", VISION_MODES[settings.vision]),
        ("grasp", GRASP_MODES[settings.grasp]),
        ("visual servoing", "off (`--no-vs`: kinematic forms)" if settings.no_vs else "on"),
        ("control / physics rate", rates),
        *(
            (f"camera `{camera}`", f"{rate:g} Hz")
            for camera, rate in settings.camera_rates_hz.items()
        ),
        ("goal tolerance", tolerance),
        (f"faults{source}", faults),
    ]


def _segment_row(s: SegmentReport) -> tuple:
    error = (
        "—"
        if s.task_error is None
        else f"{_mm(s.task_error.position_m)}, {_deg(s.task_error.angle_rad)}"
    )
    state = "—" if s.state_reached is None else f"`{_cell(s.state_reached)}`"
    return (
        s.index,
        f"`{_cell(s.transition)}`",
        s.kind,
        _yes(s.ok),
        state,
        f"{s.duration_s:.3f} s",
        f"{s.planned_duration_s:.3f} s",
        "yes" if s.visual_servoing else "no",
        error,
    )


def _object_row(o: ObjectReport, settings: RunSettings) -> tuple:
    known = o.position_error_m is not None and o.angle_error_rad is not None
    within = known and (
        o.position_error_m <= settings.goal_position_tolerance_m
        and o.angle_error_rad <= settings.goal_angle_tolerance_rad
    )
    return f"`{o.name}`", _mm(o.position_error_m), _deg(o.angle_error_rad), _yes(within)


def _timing_rows(t: Timing) -> list[tuple]:
    return [
        ("control ticks", t.ticks),
        ("simulated / wall time", f"{t.simulated_s:.3f} s / {t.wall_s:.3f} s"),
        ("tick p50 / p95", f"{t.tick_p50_s * 1000:.3f} ms / {t.tick_p95_s * 1000:.3f} ms"),
        ("real-time factor", f"{t.real_time_factor:.2f}×"),
    ]


def report_markdown(report: RunReport) -> str:
    """``report.md``: the result, then settings, segments, objects and timing as tables."""
    lines = [f"# Run report: {'succeeded' if report.success else 'FAILED'}", ""]
    failure = report.failure
    if failure is not None:
        where = (
            "outside any segment (at the end of the run)"
            if failure.segment is None
            else f"in segment {failure.segment}"
        )
        lines += [f"**Failure** {where}: `{failure.cause.value}`: {failure.message}", ""]
    segment_header = (
        "#",
        "transition",
        "kind",
        "ok",
        "state reached",
        "duration",
        "planned",
        "VS",
        "final task error",
    )
    object_header = ("object", "position error", "angle error", "within tolerance")
    lines += [
        "## Settings",
        "",
        *_table(("setting", "value"), _settings_rows(report.settings)),
        "",
        "## Segments",
        "",
        *_table(segment_header, [_segment_row(s) for s in report.segments]),
        "",
        "## Objects: final error against the goal",
        "",
        *_table(object_header, [_object_row(o, report.settings) for o in report.objects]),
        "",
        "## Timing (wall clock)",
        "",
        *_table(("figure", "value"), _timing_rows(report.timing)),
        "",
    ]
    if report.attempts is not None:
        lines += _attempt_lines(report.attempts, segment_header)
    return "\n".join(lines)


def _attempt_lines(attempts: list[RecoveryAttempt], segment_header: tuple[str, ...]) -> list[str]:
    """``## Recovery``: one row per attempt, then the segments each attempt's plan ran."""
    lines = ["## Recovery", ""]
    if not attempts:
        return lines + ["Recovery was on; no recoverable failure happened.", ""]
    rows = [(a.index, f"`{a.cause.value}`", "—" if a.failed_segment is None else a.failed_segment,
             f"{a.t_start_s:.3f} s", "—" if a.estimated_state is None else f"`{_cell(a.estimated_state)}`",
             "—" if a.planning_time_s is None else f"{a.planning_time_s:.2f} s", a.outcome,
             "—" if a.failure is None else _cell(f"{a.failure.cause.value}: {a.failure.message}"))
            for a in attempts]
    lines += [*_table(("attempt", "after", "in segment", "at", "estimated state", "planning", "outcome",
                       "failure"), rows), ""]
    for a in attempts:
        if a.segments:
            lines += [f"### Attempt {a.index}: segments of its plan", "",
                      *_table(segment_header, [_segment_row(s) for s in a.segments]), ""]
    return lines
