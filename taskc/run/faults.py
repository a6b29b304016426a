"""The faults file: what the simulated world does differently from the spec (``version: 1``).

A run (``taskc run --sim --faults F``) injects faults at the boundaries of the loop only:
the simulation (object poses, slip, joint offsets, friction, drops) and the vision
(extrinsics, noise, latency, dropout), never inside control. The file is YAML::

    version: 1
    faults:
      - {type: object_pose_error, object: cube, offset_m: [0.015, 0.0, 0.0], rotation_deg: [0.0, 0.0, 10.0]}

and is loaded like a spec: ruamel.yaml positions, strict pydantic models (unknown keys,
wrong types and lengths refused), every problem a :class:`~taskc.errors.SpecIssue` with
``file:line:col``, dotted path and hint, all of them at once in one
:class:`~taskc.errors.SpecError`. :func:`check_faults_against` then checks the names a
fault uses against a spec (objects, joints, cameras, surfaces) and a plan's segments.

Conventions (units in the key names; SI otherwise):

* ``rotation_deg`` is ``[roll, pitch, yaw]`` in degrees, the spec's ``rpy`` convention:
  ``R_e = Rz(yaw) Ry(pitch) Rx(roll)``, rotations about the fixed axes x, then y, then z.
* An *offset* error ``(offset_m, R_e)`` applied to a pose ``(p, R)`` expressed in a frame F
  gives ``(p + offset_m, R_e R)``: the thing is displaced along F's axes and turned about
  its own origin, about F's axes. F is the world for :class:`ObjectPoseError`, the gripper
  for :class:`Slip`, the camera for the bias of :class:`VisionNoise`.
* :class:`CameraExtrinsicError` is expressed in the camera's own frame instead:
  ``T_true = T_model E``, i.e. ``(p + R offset_m, R R_e)``.

Ranged draws (campaigns) are not part of this format: values are plain numbers, and a
fault's optional ``seed`` seeds its own random draws (noise, dropout) only.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator
from scipy.spatial.transform import Rotation

from taskc.errors import SpecError, SpecIssue
from taskc.spec.loader import SpecDocument, read_yaml_text
from taskc.spec.messages import show, validation_issues
from taskc.spec.models import Name
from taskc.spec.resolve import resolve_path
from taskc.spec.schema import DRAFT_07, _to_draft_07
from taskc.spec.suggest import did_you_mean
from taskc.spec.urdf_info import read_urdf
from taskc.spec.yamlsource import DocPath, SourceMap, dotted, parse_yaml

if TYPE_CHECKING:
    from taskc.world.world import World

FAULTS_SCHEMA_FILENAME = "taskc-faults.schema.json"

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
#: A name, or a robot-scoped one (``panda/camera``, ``env/table_top``).
ScopedName = Annotated[
    str,
    Field(
        pattern=r"^[A-Za-z_][A-Za-z0-9_\-]*(/[A-Za-z_][A-Za-z0-9_\-]*)?$",
        min_length=1,
        max_length=129,
    ),
]
Probability = Annotated[float, Field(ge=0, le=1)]


def _zero3() -> list[float]:
    return [0.0, 0.0, 0.0]


def rotation_from_rpy_deg(rpy_deg: Sequence[float]) -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` (3x3) from ``[roll, pitch, yaw]`` in degrees."""
    return Rotation.from_euler("xyz", rpy_deg, degrees=True).as_matrix()


class _Fault(BaseModel):
    """Base of every fault: immutable, unknown keys refused, finite numbers, an optional seed."""

    model_config = ConfigDict(
        extra="forbid", frozen=True, validate_default=True, allow_inf_nan=False
    )

    seed: int | None = Field(default=None, ge=0, description="Seeds this fault's own random draws.")


class _OffsetError(_Fault):
    """A rigid error: ``offset_m`` and ``rotation_deg`` (roll, pitch, yaw), applied as
    ``(p + o, R_e R)``."""

    offset_m: Vec3 = Field(default_factory=_zero3, description="Displacement [x, y, z] (m).")
    rotation_deg: Vec3 = Field(
        default_factory=_zero3,
        description="[roll, pitch, yaw] (deg), R_e = Rz(yaw) Ry(pitch) Rx(roll).",
    )

    def rotation(self) -> np.ndarray:
        """``R_e`` (3x3)."""
        return rotation_from_rpy_deg(self.rotation_deg)

    def apply(self, position: np.ndarray, rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The erroneous pose ``(p + offset_m, R_e R)`` of ``(p, R)``, both in the fault's frame."""
        return np.asarray(position, dtype=float) + self.offset_m, self.rotation() @ rotation


class ObjectPoseError(_OffsetError):
    """The object is not where the spec puts it: its true initial pose is the spec's, with the
    offset along the world axes and the rotation about its origin, about the world axes."""

    type: Literal["object_pose_error"]
    object: Name


class Slip(_OffsetError):
    """The object moves in the gripper once grasped: after the gripper closes at the end of the
    grasp segment ``after``, the object's pose in the gripper frame gets the offset (gripper axes)
    and the rotation (about the object's origin, gripper axes)."""

    type: Literal["slip"]
    object: Name
    after: Annotated[int, Field(ge=0)] | Literal["first_grasp"] = Field(
        default="first_grasp", description="Index of a grasp segment of the plan, or `first_grasp`."
    )

    @field_validator("after", mode="wrap")
    @classmethod
    def _one_message(cls, value, handler):
        try:
            return handler(value)
        except ValidationError:
            raise ValueError(
                f"expected a grasp segment's index (an integer >= 0) or `first_grasp`, "
                f"got {show(value)}"
            ) from None


class JointOffset(_Fault):
    """A calibration error: when the runtime commands or measures ``q`` on this revolute joint,
    the simulated joint is at ``q + offset_rad`` (the model and the real robot disagree)."""

    type: Literal["joint_offset"]
    joint: str = Field(
        min_length=1, description="A joint name, or `<robot>/<joint>` where ambiguous."
    )
    offset_rad: float


class CameraExtrinsicError(_Fault):
    """The camera is not where the spec mounts it: ``T_link_camera_true = T_link_camera E`` with
    ``E = (R_e, offset_m)`` in the camera's own frame (OpenCV axes: z forward, x right, y down)."""

    type: Literal["camera_extrinsic_error"]
    camera: ScopedName = Field(description="A camera name, or `<robot>/<camera>` where ambiguous.")
    offset_m: Vec3 = Field(
        default_factory=_zero3, description="Displacement along the camera's axes (m)."
    )
    rotation_deg: Vec3 = Field(
        default_factory=_zero3, description="[roll, pitch, yaw] (deg) about the camera's own axes."
    )

    def rotation(self) -> np.ndarray:
        """``R_e`` (3x3)."""
        return rotation_from_rpy_deg(self.rotation_deg)

    def apply(self, position: np.ndarray, rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The true camera pose ``(p + R offset_m, R R_e)`` of the modelled one ``(p, R)``."""
        rotation = np.asarray(rotation, dtype=float)
        return np.asarray(
            position, dtype=float
        ) + rotation @ self.offset_m, rotation @ self.rotation()


class _VisionFault(_Fault):
    camera: ScopedName | None = Field(
        default=None, description="The camera affected (default: every camera)."
    )


class VisionNoise(_VisionFault):
    """Errors of each tag pose measured in the camera frame: a white Gaussian term (standard
    deviations ``position_m`` per axis and ``angle_deg`` about a random axis) plus a constant
    bias (``bias_position_m``, ``bias_rotation_deg``), applied as ``(p + o, R_e R)`` in camera
    axes."""

    type: Literal["vision_noise"]
    position_m: float = Field(default=0.0, ge=0, description="Standard deviation per axis (m).")
    angle_deg: float = Field(
        default=0.0, ge=0, description="Standard deviation of the rotation angle (deg)."
    )
    bias_position_m: Vec3 = Field(
        default_factory=_zero3, description="Constant offset in camera axes (m)."
    )
    bias_rotation_deg: Vec3 = Field(
        default_factory=_zero3, description="Constant [roll, pitch, yaw] (deg)."
    )

    def perturb(
        self, position: np.ndarray, rotation: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        """The measured pose ``(p + b + n, R_b R_n R)`` of the true tag pose ``(p, R)`` (camera).

        ``n ~ N(0, position_m^2 I)``; ``R_n`` turns by ``N(0, angle_deg^2)`` degrees about a
        uniformly random axis; ``(b, R_b)`` is the bias. Draws come from ``rng`` only.
        """
        noise = rng.normal(0.0, self.position_m, 3)
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        turn = Rotation.from_rotvec(axis * np.radians(rng.normal(0.0, self.angle_deg))).as_matrix()
        bias = rotation_from_rpy_deg(self.bias_rotation_deg)
        measured = np.asarray(position, dtype=float) + self.bias_position_m + noise
        return measured, bias @ turn @ rotation


class VisionLatency(_VisionFault):
    """Each measurement reaches estimation ``latency_s`` after the image it comes from was taken."""

    type: Literal["vision_latency"]
    latency_s: float = Field(ge=0)


class VisionDropout(_VisionFault):
    """Each image yields no detection with probability ``probability``: during the run-time window
    ``[from_s, to_s)`` (either end optional), or during the plan segment ``segment``, or always."""

    type: Literal["vision_dropout"]
    probability: Probability
    from_s: float | None = Field(default=None, ge=0, description="Window start, run time (s).")
    to_s: float | None = Field(default=None, gt=0, description="Window end, run time (s).")
    segment: int | None = Field(
        default=None, ge=0, description="Index of a plan segment, instead of a window."
    )

    @model_validator(mode="after")
    def _one_window(self):
        if self.segment is not None and (self.from_s is not None or self.to_s is not None):
            raise ValueError(
                "give either a time window (`from_s`, `to_s`) or a `segment`, not both"
            )
        if self.from_s is not None and self.to_s is not None and self.to_s <= self.from_s:
            raise ValueError(
                f"the window ends (to_s {self.to_s:g}) before it starts (from_s {self.from_s:g})"
            )
        return self


class FrictionChange(_Fault):
    """The simulated lateral friction of an object, or of the body under an environment contact
    surface, is multiplied by ``lateral_friction_factor``."""

    type: Literal["friction_change"]
    object: Name | None = None
    surface: ScopedName | None = Field(
        default=None, description="An environment contact surface (`env/<name>`)."
    )
    lateral_friction_factor: float = Field(gt=0)

    @model_validator(mode="after")
    def _one_target(self):
        if (self.object is None) == (self.surface is None):
            raise ValueError("give exactly one of `object` or `surface`")
        return self


class Drop(_Fault):
    """The gripper holding ``object`` opens at ``at_fraction`` of the planned duration of the plan
    segment ``segment`` (0 its start, 1 its end)."""

    type: Literal["drop"]
    object: Name
    segment: int = Field(ge=0, description="Index of the plan's segment.")
    at_fraction: Probability = 0.5


Fault = Annotated[
    ObjectPoseError
    | Slip
    | JointOffset
    | CameraExtrinsicError
    | VisionNoise
    | VisionLatency
    | VisionDropout
    | FrictionChange
    | Drop,
    Field(discriminator="type"),
]


class FaultsFile(BaseModel):
    """A whole faults file."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    version: Literal[1] = Field(description="Faults file format version.")
    faults: list[Fault] = Field(default_factory=list)


@dataclass(frozen=True)
class FaultsDocument:
    """A loaded faults file: the typed model, the file it came from, where each key is written."""

    content: FaultsFile
    file: str
    source_map: SourceMap = field(default_factory=SourceMap)

    @property
    def faults(self) -> list:
        return self.content.faults

    def issue(self, path: DocPath, message: str, hint: str | None = None) -> SpecIssue:
        """A positioned error about the value at document ``path`` (``("faults", 0, "object")``)."""
        where = self.source_map.value(path)
        return SpecIssue(
            self.file,
            where.line if where else None,
            where.column if where else None,
            dotted(path),
            message,
            hint,
        )


# --------------------------------------------------------------------------- loading


def load_faults(path: str | Path) -> FaultsDocument:
    """Read and validate the faults file at ``path``; :class:`SpecError` lists every problem."""
    path = Path(path)
    return load_faults_text(read_yaml_text(path, "a faults file"), file=str(path))


def load_faults_text(text: str, file: str) -> FaultsDocument:
    """Validate faults ``text`` (issues name ``file``)."""
    parsed = parse_yaml(text, file)
    if parsed.issues:
        raise SpecError(issues=[_faults_hint(i) for i in parsed.issues])
    if not isinstance(parsed.data, dict):
        raise SpecError(
            issues=[
                SpecIssue(
                    file,
                    1,
                    1,
                    "",
                    "a faults file must be a mapping (`version:`, `faults:`), "
                    f"got {show(parsed.data)}",
                    hint=EXAMPLE_HINT,
                )
            ]
        )
    try:
        content = FaultsFile.model_validate(parsed.data, strict=True)
    except ValidationError as error:
        raise SpecError(
            issues=validation_issues(error, FaultsFile, parsed.data, parsed.source_map, file)
        ) from None
    document = FaultsDocument(content, file, parsed.source_map)
    repeated = _repeated_faults(document)
    if repeated:
        raise SpecError(issues=repeated)
    return document


EXAMPLE_HINT = (
    "for example `version: 1` then `faults: [{type: object_pose_error, object: cube, "
    "offset_m: [0.015, 0, 0]}]`"
)


def _faults_hint(issue: SpecIssue) -> SpecIssue:
    """The YAML reader's issue, with a faults-file hint where it gives a spec one."""
    if issue.message == "the file is empty":
        return SpecIssue(
            issue.file, issue.line, issue.column, issue.path, issue.message, EXAMPLE_HINT
        )
    return issue


def _target(fault) -> tuple[str, str] | None:
    """What a fault acts on, for faults of which one per target makes sense (else None)."""
    if isinstance(fault, ObjectPoseError):
        return "object", fault.object
    if isinstance(fault, JointOffset):
        return "joint", fault.joint
    if isinstance(fault, CameraExtrinsicError):
        return "camera", fault.camera
    if isinstance(fault, (VisionNoise, VisionLatency)):
        return "camera", fault.camera or "(every camera)"
    if isinstance(fault, FrictionChange):
        return ("object", fault.object) if fault.object is not None else ("surface", fault.surface)
    return None


def _repeated_faults(document: FaultsDocument) -> list[SpecIssue]:
    """Two faults of one type on one target contradict each other: each repeat is an error."""
    first: dict[tuple, int] = {}
    issues = []
    for index, fault in enumerate(document.faults):
        target = _target(fault)
        if target is None:
            continue
        key = (fault.type, *target)
        if key in first:
            line = document.source_map.value(("faults", first[key]))
            issues.append(
                document.issue(
                    ("faults", index),
                    f"a second `{fault.type}` fault on {target[0]} `{target[1]}`",
                    f"fault {first[key]} (line {line.line if line else '?'}) already sets it; "
                    "keep one",
                )
            )
        else:
            first[key] = index
    return issues


# --------------------------------------------------------------------------- cross-check


def check_faults_against(
    document: FaultsDocument,
    world_or_spec: World | SpecDocument,
    segment_kinds: Sequence[str] | None = None,
) -> list[SpecIssue]:
    """Errors for faults naming objects, joints, cameras, surfaces or segments that do not exist.

    ``world_or_spec`` gives the names (a :class:`~taskc.world.world.World` or a loaded spec);
    ``segment_kinds`` are the kinds of the plan's segments in order (``"grasp"``, ``"lift"``,
    ...), from the bundle; without them segment indices are not checked. Joint offsets must
    name a revolute or continuous joint. Returns the issues ordered by position (empty: all known).
    """
    names = FaultNames.of(world_or_spec)
    issues: list[SpecIssue] = []
    for index, fault in enumerate(document.faults):
        here = ("faults", index)
        for key, kind in (
            ("object", "object"),
            ("camera", "camera"),
            ("joint", "joint"),
            ("surface", "surface"),
        ):
            value = getattr(fault, key, None)
            if value is not None:
                problem = names.problem(kind, value)
                if problem:
                    issues.append(document.issue(here + (key,), *problem))
        if isinstance(fault, JointOffset) and not names.problem("joint", fault.joint):
            joint_type = names.joint_types[names.resolve("joint", fault.joint)]
            if joint_type not in ("revolute", "continuous"):
                issues.append(
                    document.issue(
                        here + ("joint",),
                        f"joint `{fault.joint}` is {joint_type}",
                        "offset_rad applies to revolute and continuous joints",
                    )
                )
        if segment_kinds is not None:
            issues += _segment_issues(document, index, fault, list(segment_kinds))
    return sorted(issues, key=lambda i: (i.line or 0, i.column or 0))


def _segment_issues(
    document: FaultsDocument, index: int, fault, kinds: list[str]
) -> list[SpecIssue]:
    here = ("faults", index)
    count = (
        f"the plan has {len(kinds)} segment{'' if len(kinds) == 1 else 's'} (0 to {len(kinds) - 1})"
    )
    grasps = [i for i, kind in enumerate(kinds) if kind == "grasp"]
    if isinstance(fault, Slip):
        if fault.after == "first_grasp":
            if not grasps:
                return [
                    document.issue(here + ("after",), "the plan has no grasp segment to slip after")
                ]
        elif fault.after >= len(kinds):
            return [document.issue(here + ("after",), f"no segment {fault.after}", count)]
        elif kinds[fault.after] != "grasp":
            return [
                document.issue(
                    here + ("after",),
                    f"segment {fault.after} is a {kinds[fault.after]}, not a grasp",
                    f"grasp segments: {', '.join(map(str, grasps)) or 'none'}",
                )
            ]
    segment = getattr(fault, "segment", None)
    if segment is not None and segment >= len(kinds):
        return [document.issue(here + ("segment",), f"no segment {segment}", count)]
    return []


@dataclass
class FaultNames:
    """The names faults may use, per kind (``object``, ``joint``, ``camera``, ``surface``):
    each scoped name (``panda/panda_joint2``, ``env/table_top``) and its short form.

    The runtime resolves a fault's target with :meth:`resolve` after the cross-check passed.
    """

    scoped: dict[str, dict[str, str]]
    joint_types: dict[str, str]

    @classmethod
    def of(cls, world_or_spec: World | SpecDocument) -> FaultNames:
        """The names of the spec (loaded, or the one a world was built from)."""
        document = (
            world_or_spec if isinstance(world_or_spec, SpecDocument) else world_or_spec.document
        )
        spec = document.spec
        joints: dict[str, str] = {}
        joint_types: dict[str, str] = {}
        for robot in spec.robots:
            urdf = read_urdf(
                resolve_path(robot.urdf, document.base_dir, robot.package_dirs, "URDF")
            )
            for name in urdf.movable_joints:
                joints[f"{robot.name}/{name}"] = name
                joint_types[f"{robot.name}/{name}"] = urdf.joints[name].type
        cameras = {
            f"{r.name}/{r.camera.name}": r.camera.name for r in spec.robots if r.camera is not None
        }
        surfaces = {f"env/{s.name}": s.name for s in spec.environment.contact_surfaces}
        objects = {o.name: o.name for o in spec.objects}
        return cls(
            {"object": objects, "joint": joints, "camera": cameras, "surface": surfaces},
            joint_types,
        )

    def resolve(self, kind: str, name: str) -> str | None:
        """The scoped name ``name`` stands for: itself, or the one with that short form."""
        table = self.scoped[kind]
        if name in table:
            return name
        matches = [scoped for scoped, short in table.items() if short == name]
        return matches[0] if len(matches) == 1 else None

    def problem(self, kind: str, name: str) -> tuple[str, str] | None:
        """(message, hint) when ``name`` is no known ``kind`` or is ambiguous, else None."""
        if self.resolve(kind, name) is not None:
            return None
        table = self.scoped[kind]
        matches = sorted(scoped for scoped, short in table.items() if short == name)
        if matches:
            return f"{kind} `{name}` is ambiguous", "write one of " + ", ".join(
                f"`{m}`" for m in matches
            )
        if not table:
            return f"no {kind} `{name}`: the spec has no {kind}s", None
        known = sorted(set(table) | set(table.values()))
        listed = ", ".join(sorted(table))
        hint = did_you_mean(name, known)
        return f"no {kind} `{name}` in the spec", (
            hint + " " if hint else ""
        ) + f"{kind}s: {listed}"


# --------------------------------------------------------------------------- schema


def faults_json_schema() -> dict:
    """The draft-07 JSON Schema of a faults file."""
    schema = _to_draft_07(FaultsFile.model_json_schema(mode="validation"))
    schema.pop("title", None)
    return {"$schema": DRAFT_07, "title": "taskc faults file", **schema}


def faults_schema_text() -> str:
    """The schema as written to disk (stable key order, trailing newline)."""
    return json.dumps(faults_json_schema(), indent=2, ensure_ascii=False) + "\n"
