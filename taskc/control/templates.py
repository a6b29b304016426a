"""Controller templates: which PlaCo task stack each kind of transition gets (paper IV-B, Fig. 6).

A template is data, one YAML file per transition kind (``grasp``, ``release``,
``lift``, ``put``, ``loop``, ``other``) in a template directory. Each lists its
tasks in decreasing priority, in the paper's three levels:

1. system tasks (``fixed_base``, ``joint_limits``, ``velocity_limits``; for a legged robot
   ``feet_contact`` and ``com_in_support``): PlaCo hard constraints;
2. the transition's own task (``relative_pose``): PlaCo ``scaled`` (or ``hard``);
3. the ``posture`` task tracking the planned joint trajectory (eq. 5): PlaCo ``soft``.

Templates are loaded like specs: ruamel.yaml positions, pydantic models, and
every problem reported as a :class:`~taskc.errors.SpecIssue` with line:column.
The built-in templates are package data (``taskc/data/templates/``, found through
:mod:`taskc.data`); a user directory may override any subset of the kinds (the
others stay built-in).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from taskc.data import templates_dir
from taskc.errors import SpecError, SpecIssue
from taskc.spec.messages import validation_issues
from taskc.spec.yamlsource import SourceMap, dotted, parse_yaml

TEMPLATE_VERSION = 1
KINDS = ("grasp", "release", "lift", "put", "loop", "other")
SYSTEM_TASKS = ("fixed_base", "joint_limits", "velocity_limits", "feet_contact", "com_in_support")
#: System tasks of a legged (floating-base) robot: its feet fixed on the ground, its centre of mass over
#: their support polygon. Templates may list them; they apply to floating-base robots only.
LEGGED_TASKS = ("feet_contact", "com_in_support")
TEMPLATE_SCHEMA_FILENAME = "taskc-template.schema.json"

#: Which relation a transition kind's own task may regulate (paper IV-B d, e, f).
RELATIONS_BY_KIND = {
    "grasp": ("object_in_gripper",),
    "release": ("object_in_gripper",),
    "lift": ("object_in_surface",),
    "put": ("object_in_surface",),
    "loop": ("gripper_in_gripper", "object_in_gripper"),
    "other": (),
}


def builtin_template_dir() -> Path:
    """The built-in templates directory shipped with taskc (package data)."""
    return templates_dir()


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_default=True, allow_inf_nan=False)


class VisionOptions(_Strict):
    """When to measure a relative pose by visual servoing (eq. 7) instead of by kinematics."""

    use: bool = Field(default=True, description="Try visual servoing when both ends carry visual features.")
    min_visible_fraction: float = Field(
        default=1.0, gt=0, le=1,
        description="Fraction of the segment's samples at which every needed tag must be predicted visible.")
    min_tag_pixels: float = Field(default=15.0, ge=0,
                                  description="Smallest tag edge in the image (px) counted as visible.")
    hand_change: bool = Field(
        default=True,
        description="Servo a grasp or release of an object another gripper of the same robot holds (a change "
                    "of hands); `false`: the kinematic fallback there (the paper's box flip, Fig. 8).")


class FallbackOptions(_Strict):
    """The non-visual form of a relative pose task, used where vision is not possible or not predicted visible."""

    measure: Literal["kinematics", "omit"] = Field(
        default="kinematics",
        description="`kinematics`: measured by joint encoders and the state estimate; `omit`: drop the task.")
    reference: Literal["plan", "frozen_at_start"] = Field(
        default="plan",
        description="`plan`: the relative pose along the plan (eq. 5); `frozen_at_start`: the value measured "
                    "by the encoders when the segment starts (paper IV-B f).")


class TaskTemplate(_Strict):
    """One task of a stack."""

    type: Literal["fixed_base", "joint_limits", "velocity_limits", "feet_contact", "com_in_support",
                  "relative_pose", "posture"] = Field(
        description="System tasks (level 1): `fixed_base`, `joint_limits`, `velocity_limits`, and for a legged "
                    "(floating-base) robot `feet_contact` (feet fixed) and `com_in_support` (centre of mass over "
                    "the feet's support polygon); `relative_pose` (level 2); `posture` (level 3).")
    name: str | None = Field(default=None, description="Name shown by `taskc inspect` (default: the type).")
    level: Literal[1, 2, 3] = Field(description="Paper level: 1 system, 2 transition task, 3 posture.")
    priority: Literal["hard", "scaled", "soft"] = Field(description="PlaCo priority.")
    weight: float = Field(default=1.0, gt=0, description="Weight among soft tasks (PlaCo `configure`).")
    orientation_weight: float = Field(default=1.0, gt=0,
                                      description="Relative pose tasks: weight of the rotation part.")
    gain: float | None = Field(
        default=None, gt=0,
        description="Convergence rate (1/s) of the task error; absent: dead-beat (the error is closed in one tick).")
    relation: Literal["object_in_gripper", "object_in_surface", "gripper_in_gripper"] | None = Field(
        default=None, description="relative_pose only: which relative pose is regulated.")
    requires: Literal["always", "double_grasp"] = Field(
        default="always", description="`double_grasp`: only when an object is held by two grippers along the segment.")
    vision: VisionOptions = Field(default_factory=VisionOptions)
    fallback: FallbackOptions = Field(default_factory=FallbackOptions)

    @model_validator(mode="after")
    def _consistent(self):
        if self.type in SYSTEM_TASKS:
            if self.level != 1:
                raise ValueError(f"`{self.type}` is a system task: its level is 1")
            if self.priority != "hard":
                raise ValueError(f"`{self.type}` is a system task: its priority is `hard`")
        if self.type == "relative_pose":
            if self.relation is None:
                raise ValueError("a relative_pose task needs a `relation`")
            if self.level != 2:
                raise ValueError("a relative_pose task is the transition's task: its level is 2")
        elif self.relation is not None:
            raise ValueError(f"`relation` only applies to relative_pose tasks, not `{self.type}`")
        if self.type == "posture" and self.level != 3:
            raise ValueError("the posture task is level 3")
        if self.level == 3 and self.priority != "soft":
            raise ValueError("level 3 tasks are `soft` in PlaCo (weights order them)")
        return self

    @property
    def display_name(self) -> str:
        return self.name or (f"{self.type}:{self.relation}" if self.relation else self.type)


class GripperActions(_Strict):
    """Finger commands at the segment's boundaries (`keep`: leave the fingers as they are)."""

    at_start: Literal["open", "close", "keep"] = "keep"
    at_end: Literal["open", "close", "keep"] = "keep"


class Template(_Strict):
    """A controller template for one transition kind."""

    version: Literal[1] = Field(default=TEMPLATE_VERSION, description="Template format version.")
    kind: Literal["grasp", "release", "lift", "put", "loop", "other"]
    description: str = ""
    tasks: list[TaskTemplate] = Field(min_length=1, description="Tasks in decreasing priority.")
    gripper: GripperActions = Field(default_factory=GripperActions)

    @model_validator(mode="after")
    def _ordered(self):
        levels = [t.level for t in self.tasks]
        if levels != sorted(levels):
            raise ValueError("tasks must be listed in decreasing priority (level 1, then 2, then 3)")
        if not any(t.type == "posture" for t in self.tasks):
            raise ValueError("a stack needs a `posture` task (level 3) tracking the planned trajectory")
        return self


@dataclass
class TemplateSet:
    """The template of every kind, and the file each came from."""

    templates: dict[str, Template]
    sources: dict[str, Path]
    warnings: list[SpecIssue] = field(default_factory=list)

    def __getitem__(self, kind: str) -> Template:
        return self.templates[kind]


_CACHE: dict[tuple, Template] = {}


def load_template(path: str | Path) -> Template:
    """Read and validate one template file; raises :class:`SpecError` with every issue (line:column).

    Valid templates are cached by (path, mtime, size): a copy is returned.
    """
    path = Path(path)
    try:
        stat = path.stat()
        key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size)
    except OSError:
        key = None
    if key in _CACHE:
        return _CACHE[key].model_copy(deep=True)
    template = _load_template_uncached(path)
    if key is not None:
        _CACHE[key] = template.model_copy(deep=True)
    return template


def _load_template_uncached(path: Path) -> Template:
    shown = str(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise SpecError(issues=[SpecIssue(shown, None, None, "", "template file not found")]) from None
    except (OSError, UnicodeDecodeError) as error:
        raise SpecError(issues=[SpecIssue(shown, None, None, "", f"cannot read template: {error}")]) from None
    return load_template_text(text, shown, expected_kind=path.stem if path.stem in KINDS else None)


def load_template_text(text: str, file: str, expected_kind: str | None = None) -> Template:
    parsed = parse_yaml(text, file)
    if parsed.issues:
        raise SpecError(issues=parsed.issues)
    data = parsed.data
    if not isinstance(data, dict):
        raise SpecError(issues=[SpecIssue(file, 1, 1, "", "a template is a mapping with `kind` and `tasks`")])
    try:
        template = Template.model_validate(data)
    except ValidationError as error:
        raise SpecError(issues=validation_issues(error, Template, data, parsed.source_map, file)) from None
    issues = _crosscheck(template, parsed.source_map, file, expected_kind)
    if issues:
        raise SpecError(issues=issues)
    return template


def _crosscheck(template: Template, source_map: SourceMap, file: str, expected_kind: str | None) -> list[SpecIssue]:
    issues = []

    def issue(path: tuple, message: str, hint: str | None = None):
        where = source_map.value(path)
        issues.append(SpecIssue(file, where.line if where else None, where.column if where else None,
                                dotted(path), message, hint))

    if expected_kind is not None and template.kind != expected_kind:
        issue(("kind",), f"file {Path(file).name} holds the template of kind `{template.kind}`",
              hint=f"name the file {template.kind}.yaml, or set `kind: {expected_kind}`")
    allowed = RELATIONS_BY_KIND[template.kind]
    for index, task in enumerate(template.tasks):
        if task.relation is not None and task.relation not in allowed:
            allowed_text = ", ".join(f"`{a}`" for a in allowed) or "none (no transition task)"
            issue(("tasks", index, "relation"),
                  f"a `{template.kind}` transition cannot regulate `{task.relation}`",
                  hint=f"allowed here: {allowed_text}")
        if task.requires == "double_grasp" and template.kind != "loop":
            issue(("tasks", index, "requires"), "`double_grasp` only applies to loop transitions")
    return issues


def load_templates(directory: str | Path | None = None) -> TemplateSet:
    """The templates of every kind: from ``directory`` where it has ``<kind>.yaml``, else built-in.

    Every file of the user directory is validated; all issues of all files are raised together.
    """
    builtin = builtin_template_dir()
    templates: dict[str, Template] = {}
    sources: dict[str, Path] = {}
    issues: list[SpecIssue] = []
    if directory is not None:
        directory = Path(directory)
        if not directory.is_dir():
            raise SpecError(issues=[SpecIssue(str(directory), None, None, "", "template directory not found")])
        files = sorted(list(directory.glob("*.yaml")) + list(directory.glob("*.yml")))
        if not files:
            raise SpecError(issues=[SpecIssue(str(directory), None, None, "",
                                              "no template (*.yaml) in this directory",
                                              hint=f"one file per kind: {', '.join(KINDS)}")])
        for path in files:
            try:
                template = load_template(path)
            except SpecError as error:
                issues.extend(error.issues)
                continue
            if template.kind in templates:
                issues.append(SpecIssue(str(path), None, None, "kind",
                                        f"a second template of kind `{template.kind}` "
                                        f"(first: {sources[template.kind]})"))
                continue
            templates[template.kind] = template
            sources[template.kind] = path
    if issues:
        raise SpecError(issues=issues)
    for kind in KINDS:
        if kind not in templates:
            path = builtin / f"{kind}.yaml"
            templates[kind] = load_template(path)
            sources[kind] = path
    return TemplateSet(templates, sources)


def template_json_schema() -> dict:
    """Draft-07 JSON Schema of a template file (for editors; kept in sync by a test)."""
    from taskc.spec.schema import DRAFT_07, _to_draft_07

    schema = _to_draft_07(Template.model_json_schema(mode="validation"))
    schema.pop("title", None)
    return {"$schema": DRAFT_07, "title": "taskc controller template", **schema}


def template_schema_text() -> str:
    return json.dumps(template_json_schema(), indent=2, ensure_ascii=False) + "\n"
