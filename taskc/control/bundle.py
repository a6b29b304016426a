"""Controller bundles on disk: their types, their one writer and their one reader.

Layout of a bundle directory::

    manifest.json          {"format": "taskc-bundle", "version": 1, ...} (schemas/taskc-bundle.schema.json)
    segments/000.npz       t, q, posture__<robot>, task<i>__T_a_b (see docs/controllers.md)
    segments/001.npz
    ...

The manifest (:class:`BundleManifest`, from which the JSON Schema is generated) lists
every data file with its size and sha256. A bundle is written into a temporary sibling
directory and moved into place with ``os.replace``, so a reader sees either the old
bundle or the whole new one. :func:`load_bundle` refuses a missing, truncated,
altered, foreign, other-version or malformed bundle (a manifest field of the wrong
type, an array a task names that its data file lacks, an array of the wrong shape)
with one :class:`~taskc.errors.ArtifactError` naming the file and the field.

Frames and units: poses are ``(x, y, z, qx, qy, qz, qw)`` (:data:`~taskc.artifact_model.Pose`),
in the world frame unless named otherwise (``T_a_b``: frame ``b`` in frame ``a``);
times in seconds from the segment's start; configurations ``q`` in the world layout
``q_names``.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from taskc.artifact_model import (
    ArtifactModel,
    IntPair,
    NamePair,
    NotBool,
    Pose,
    parse_artifact,
    schema_text_of,
)
from taskc.artifacts import check_format, read_json_artifact
from taskc.errors import ArtifactError, describe_os_error
from taskc.graph.graph import TRANSITION_KINDS

FORMAT = "taskc-bundle"
VERSION = 1
MANIFEST = "manifest.json"
SCHEMA_FILENAME = "taskc-bundle.schema.json"
REMEDY = "recompile the plan with `taskc compile`"

Priority = Literal["hard", "scaled", "soft"]


# --------------------------------------------------------------------------- tasks


class FrameRef(ArtifactModel):
    """One end of a relative-pose task.

    ``robot``: a frame of the controlled robot (its kinematics give it); ``measured``: a
    frame outside the robot whose world pose the runtime measures every tick (vision or
    estimate), ``planned_key`` naming the array of its planned world poses; ``held``: an
    object held by ``gripper``, following it at the grasp measured at segment start
    (``T_gripper_b``: the planned grasp).
    """

    name: str
    kind: Literal["robot", "measured", "held"]
    planned_key: str | None = None
    gripper: str | None = None
    T_gripper_b: Pose | None = None


class SampledPose(ArtifactModel):
    """The reference ``T*_a_b(t)`` sampled at every control tick (array ``key``, N x 7)."""

    kind: Literal["sampled"]
    key: str
    format: Literal["xyzquat"] = "xyzquat"


class FrozenPose(ArtifactModel):
    """The reference is ``T_a_b`` measured when the segment starts (``key``: its planned values)."""

    kind: Literal["frozen_at_start"]
    key: str
    description: str


class PostureReference(ArtifactModel):
    """Joint targets per robot: array ``keys[robot]`` (N x len(joints[robot]))."""

    kind: Literal["sampled"]
    keys: dict[str, str]
    joints: dict[str, list[str]]


class VisibilityReport(ArtifactModel):
    """Predicted tag visibility along a segment (:mod:`taskc.control.visibility`)."""

    visible_fraction: float
    samples: int
    first_failure_t: float | None
    first_failure: str | None
    min_tag_pixels: float | None
    seen_tags: list[str]


class VisionDecision(ArtifactModel):
    """Whether a task runs on vision (visual servoing), from which camera on which tags, and why."""

    task: str
    used: bool
    camera: str | None
    tags: list[str]
    visibility: VisibilityReport | None = None
    reason: str


class _TaskBase(ArtifactModel):
    name: str
    level: Annotated[Literal[1, 2, 3], NotBool]
    priority: Priority
    weight: float
    gain: float | None = Field(description="error decay rate (1/s); null: dead-beat")
    template_index: int


class FootContact(ArtifactModel):
    """A foot of a legged robot held where it stands: its sole frame ``frame`` (a link) at ``placement``
    in the world."""

    robot: str
    frame: str
    placement: Pose


class SupportPolygon(ArtifactModel):
    """A legged robot's CoM, projected on the ground, stays in ``vertices`` (world x, y, counter-clockwise)
    shrunk by ``margin`` (m)."""

    robot: str
    vertices: list[list[float]]
    margin: float


class SystemTask(_TaskBase):
    """Level 1: a solver constraint (base fixed, joint limits, velocity limits; a legged robot's feet on the
    ground, ``feet``, and its CoM over their support polygon, ``support``)."""

    type: Literal["fixed_base", "joint_limits", "velocity_limits", "feet_contact", "com_in_support"]
    robots: list[str]
    measured_inputs: list[str]
    velocity_scale: dict[str, float] | None = None
    feet: list[FootContact] | None = None
    support: list[SupportPolygon] | None = None


class PostureTask(_TaskBase):
    """Level 3: the robots' joints track the plan (eq. 5); ``masked_joints`` (fingers) are not tracked."""

    type: Literal["posture"]
    robots: list[str]
    measured_inputs: list[str]
    reference: PostureReference
    masked_joints: dict[str, list[str]]


class RelativePoseTask(_TaskBase):
    """Level 2: the pose of ``frame_b`` in ``frame_a`` tracks its reference (eq. 6, or eq. 7 on vision)."""

    type: Literal["relative_pose"]
    orientation_weight: float
    relation: Literal["object_in_gripper", "object_in_surface", "gripper_in_gripper"]
    robot: str
    frame_a: FrameRef
    frame_b: FrameRef
    measurement: Literal["vision", "kinematics"]
    measured_inputs: list[str]
    reference: Annotated[SampledPose | FrozenPose, Field(discriminator="kind")]
    error: str
    visual_servoing: VisionDecision


Task = Annotated[SystemTask | PostureTask | RelativePoseTask, Field(discriminator="type")]


# --------------------------------------------------------------------------- segments


class SegmentRoles(ArtifactModel):
    """What the segment's transition is about (from the graph's states, or the plan's geometry)."""

    source: Literal["graph", "geometry"] = Field(alias="from")
    gripper: str | None
    handle: str | None
    object: str | None
    surface: str | None
    object_surface: str | None
    second_gripper: str | None
    held_at_start: list[NamePair]
    held_at_end: list[NamePair]


class TemplateRef(ArtifactModel):
    kind: Literal[TRANSITION_KINDS]  # type: ignore[valid-type]
    file: str


class SegmentVision(ArtifactModel):
    used: bool
    reason: str
    tasks: list[VisionDecision]


class OmittedTask(ArtifactModel):
    name: str
    reason: str


class GripperAction(ArtifactModel):
    """Drive the finger ``joints`` of ``gripper`` to these values (``open`` or ``close``)."""

    gripper: str
    command: Literal["open", "close"]
    joints: dict[str, float]


class GripperActions(ArtifactModel):
    at_start: list[GripperAction]
    at_end: list[GripperAction]


class EntryCondition(ArtifactModel):
    state: str
    q_tolerance: float
    description: str


class EndCondition(ArtifactModel):
    state: str
    after_s: float
    position_tolerance: float
    orientation_tolerance: float
    description: str


class BundleSegment(ArtifactModel):
    """The controller of one plan segment: its stack, gripper actions, entry and end conditions.

    ``data`` is the data file holding its arrays: ``t`` (ticks, from 0), ``q`` (the planned
    world configuration per tick) and the arrays its tasks name.
    """

    index: int
    transition: str
    kind: Literal[TRANSITION_KINDS]  # type: ignore[valid-type]
    source_state: str
    target_state: str
    t_start: float
    duration_s: float
    ticks: int
    robots: list[str]
    roles: SegmentRoles
    template: TemplateRef
    visual_servoing: SegmentVision
    tasks: list[Task]
    omitted_tasks: list[OmittedTask]
    gripper_actions: GripperActions
    entry_condition: EntryCondition
    end_condition: EndCondition
    data: str

    def array_keys(self) -> list[str]:
        """Every array of the data file this segment's tasks read."""
        keys = ["t", "q"]
        for task in self.tasks:
            if isinstance(task, PostureTask):
                keys += list(task.reference.keys.values())
            elif isinstance(task, RelativePoseTask):
                keys.append(task.reference.key)
                keys += [f.planned_key for f in (task.frame_a, task.frame_b) if f.planned_key]
        return keys


# --------------------------------------------------------------------------- manifest


class BundleSpecRef(ArtifactModel):
    path: str
    sha256: str
    name: str


class BundlePlanRef(ArtifactModel):
    sha256: str
    seed: int | None
    graph_hash: str | None
    spec_sha256: str | None


class ControlSettings(ArtifactModel):
    rate_hz: float
    dt: float
    visual_servoing: bool
    priorities: dict[str, str]


class CameraIntrinsics(ArtifactModel):
    """Pinhole intrinsics (pixels), OpenCV convention."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float


class CameraDescription(ArtifactModel):
    """A camera on ``link`` at ``placement`` (OpenCV frame: z forward, x right, y down)."""

    name: str
    link: str
    placement: Pose
    intrinsics: CameraIntrinsics
    near: float
    far: float
    rate_hz: float


class FingerJoint(ArtifactModel):
    joint: str
    open: float
    closed: float


class GripperDescription(ArtifactModel):
    name: str
    link: str
    placement: Pose
    joints: list[FingerJoint]


class RobotDescription(ArtifactModel):
    """What a runtime needs to rebuild a robot (URDF, base pose in the world, joints, grippers, camera)."""

    name: str
    urdf: str
    urdf_sha256: str
    spec_urdf: str
    base_pose: Pose
    fixed_base: bool
    joints: list[str]
    q_indices: list[int]
    velocity_scale: float
    grippers: list[GripperDescription]
    camera: CameraDescription | None


class TagDescription(ArtifactModel):
    id: int
    size: float


class ObjectDescription(ArtifactModel):
    """An object: its free-flyer's slice of ``q`` and its tags."""

    name: str
    q_slice: IntPair
    tags: list[TagDescription]

    @property
    def slice(self) -> slice:
        return slice(*self.q_slice)


class SurfaceDescription(ArtifactModel):
    """A contact surface: its owner (null: the environment) and its placement in frame ``parent``."""

    owner: str | None
    placement: Pose
    parent: str


class DataFile(ArtifactModel):
    sha256: str
    bytes: int
    arrays: list[str]


class BundleManifest(ArtifactModel):
    """``manifest.json`` of a bundle. Build one with the compiler; read one with :func:`load_bundle`."""

    format: Literal["taskc-bundle"] = FORMAT
    version: Literal[1] = VERSION
    schema_: str = Field(default=SCHEMA_FILENAME, alias="$schema")
    generator: str
    spec: BundleSpecRef
    plan: BundlePlanRef
    control: ControlSettings
    q_names: list[str]
    robots: list[RobotDescription]
    objects: list[ObjectDescription]
    surfaces: dict[str, SurfaceDescription]
    templates: dict[str, str]
    duration_s: float
    segments: list[BundleSegment]
    files: dict[str, DataFile]
    compile_time_s: float = 0.0

    def robot(self, name: str) -> RobotDescription:
        for robot in self.robots:
            if robot.name == name:
                return robot
        raise ArtifactError(f"the bundle describes no robot `{name}` (it has "
                            f"{', '.join(r.name for r in self.robots)})")


def bundle_schema_text() -> str:
    """The JSON Schema of bundle manifests, as ``taskc schema`` writes it."""
    return schema_text_of(BundleManifest, "taskc controller bundle manifest")


# --------------------------------------------------------------------------- in memory


@dataclass(frozen=True)
class SegmentData:
    """The arrays of one segment's data file (checked by :func:`load_bundle` against what its tasks read).

    ``t``: the control ticks (s, from the segment's start); ``q``: the planned world
    configuration at each tick (``q_names`` layout); :meth:`array`: an array a task names
    (a posture reference, a ``T_a_b`` series, a measured frame's planned world poses).
    """

    arrays: dict[str, np.ndarray]

    @property
    def t(self) -> np.ndarray:
        return self.arrays["t"]

    @property
    def q(self) -> np.ndarray:
        return self.arrays["q"]

    def array(self, key: str) -> np.ndarray:
        return self.arrays[key]

    def names(self) -> list[str]:
        return sorted(self.arrays)


@dataclass(frozen=True)
class CompiledBundle:
    """What the compiler returns: the manifest (``files`` still empty) and, per data file, its arrays."""

    manifest: BundleManifest
    arrays: dict[str, dict[str, np.ndarray]]

    @property
    def segments(self) -> list[BundleSegment]:
        return self.manifest.segments

    @property
    def compile_time_s(self) -> float:
        return self.manifest.compile_time_s

    def segment_data(self, index: int) -> SegmentData:
        """The arrays of segment ``index`` (its position in :attr:`segments`)."""
        return SegmentData(self.arrays[self.segments[index].data])


@dataclass(frozen=True)
class Bundle:
    """A loaded, verified bundle: the manifest and the arrays of each data file."""

    path: Path
    manifest: BundleManifest
    arrays: dict[str, dict[str, np.ndarray]]

    @property
    def segments(self) -> list[BundleSegment]:
        return self.manifest.segments

    def segment_data(self, index: int) -> SegmentData:
        """The arrays of segment ``index`` (its position in :attr:`segments`)."""
        return SegmentData(self.arrays[self.segments[index].data])


# --------------------------------------------------------------------------- writing


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue()


def manifest_text(manifest: BundleManifest) -> str:
    return json.dumps(manifest.model_dump(mode="json", by_alias=True), indent=2) + "\n"


def write_bundle(bundle: CompiledBundle, directory: str | Path) -> Path:
    """Write ``bundle`` to ``directory`` atomically (an existing bundle there is replaced)."""
    directory = Path(directory).resolve()
    if directory.exists() and not directory.is_dir():
        raise ArtifactError(f"{directory} exists and is not a directory")
    if directory.is_dir() and any(directory.iterdir()) and not (directory / MANIFEST).is_file():
        raise ArtifactError(f"{directory} is a non-empty directory that is not a bundle; refusing to replace it")
    try:
        directory.parent.mkdir(parents=True, exist_ok=True)
        temporary = Path(tempfile.mkdtemp(prefix=f".{directory.name}.", dir=directory.parent))
        os.chmod(temporary, 0o755)
    except OSError as error:
        raise ArtifactError(f"cannot write the bundle {directory}: cannot create a directory beside it: "
                            f"{describe_os_error(error)}") from None
    try:
        files = {}
        for name, arrays in bundle.arrays.items():
            data = _npz_bytes(arrays)
            target = temporary / name
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
            files[name] = DataFile(sha256=_sha256(data), bytes=len(data), arrays=sorted(arrays))
        manifest = bundle.manifest.model_copy(update={"files": files})
        (temporary / MANIFEST).write_text(manifest_text(manifest))
        if directory.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{directory.name}.old.", dir=directory.parent))
            os.replace(directory, old / "bundle")
            os.replace(temporary, directory)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(temporary, directory)
    except OSError as error:
        shutil.rmtree(temporary, ignore_errors=True)
        raise ArtifactError(f"cannot write the bundle {directory}: {describe_os_error(error)}") from None
    except BaseException:
        shutil.rmtree(temporary, ignore_errors=True)
        raise
    return directory


# --------------------------------------------------------------------------- reading


def read_manifest(directory: str | Path) -> BundleManifest:
    """The manifest of the bundle in ``directory``, checked for format, version and every field."""
    directory = Path(directory)
    if not directory.exists():
        raise ArtifactError(f"bundle {directory} not found")
    if not directory.is_dir():
        raise ArtifactError(f"{directory} is not a bundle directory (a bundle is a directory with {MANIFEST})")
    path = directory / MANIFEST
    if not path.is_file():
        raise ArtifactError(f"{directory} is not a bundle: {MANIFEST} is missing")
    document = read_json_artifact(path, "bundle manifest", f"the bundle is corrupted: {REMEDY}")
    check_format(document, path, FORMAT, VERSION, "bundle manifest", REMEDY)
    return parse_artifact(BundleManifest, document, path, "bundle manifest", f"the bundle is corrupted: {REMEDY}")


def _load_data_file(directory: Path, name: str, info: DataFile) -> dict[str, np.ndarray]:
    path = directory / name
    if not path.is_file():
        raise ArtifactError(f"bundle {directory}: data file {name} is missing")
    data = path.read_bytes()
    if len(data) != info.bytes:
        raise ArtifactError(f"bundle {directory}: data file {name} is truncated or altered "
                            f"({len(data)} bytes, the manifest says {info.bytes})")
    if _sha256(data) != info.sha256:
        raise ArtifactError(f"bundle {directory}: data file {name} does not match its sha256 in the manifest")
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            arrays = {key: npz[key] for key in npz.files}
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as error:
        raise ArtifactError(f"bundle {directory}: data file {name} is not a readable .npz ({error})") from None
    missing = set(info.arrays) - set(arrays)
    if missing:
        raise ArtifactError(f"bundle {directory}: data file {name} lacks arrays {sorted(missing)}")
    return arrays


def _check_segment_arrays(directory: Path, manifest: BundleManifest, k: int,
                          arrays: dict[str, np.ndarray]) -> None:
    """Every array segment ``k``'s tasks read exists, is finite and has the shape they expect."""
    segment = manifest.segments[k]
    where = f"bundle {directory}: segments[{k}] (data file {segment.data})"
    for key in segment.array_keys():
        if key not in arrays:
            raise ArtifactError(f"{where}: lacks the array `{key}` its tasks read; {REMEDY}")
        if not np.issubdtype(arrays[key].dtype, np.floating) or not np.all(np.isfinite(arrays[key])):
            raise ArtifactError(f"{where}: array `{key}` is not finite floats; {REMEDY}")
    ticks = segment.ticks
    expected = {"t": (ticks,), "q": (ticks, len(manifest.q_names))}
    for task in segment.tasks:
        if isinstance(task, RelativePoseTask):
            expected[task.reference.key] = (ticks, 7)
        elif isinstance(task, PostureTask):
            for robot, key in task.reference.keys.items():
                expected[key] = (ticks, len(task.reference.joints.get(robot, [])))
    for key, shape in expected.items():
        if arrays[key].shape != shape:
            raise ArtifactError(f"{where}: array `{key}` has shape {arrays[key].shape}, expected {shape}; {REMEDY}")


def load_bundle(directory: str | Path) -> Bundle:
    """Load and verify a bundle: manifest format, version and fields, every data file present, intact, hashed."""
    directory = Path(directory)
    manifest = read_manifest(directory)
    arrays = {name: _load_data_file(directory, name, info) for name, info in manifest.files.items()}
    for k, segment in enumerate(manifest.segments):
        if segment.data not in arrays:
            raise ArtifactError(f"bundle {directory}: segment {segment.index} refers to {segment.data!r}, which "
                                "the manifest does not list")
        _check_segment_arrays(directory, manifest, k, arrays[segment.data])
    return Bundle(directory, manifest, arrays)
