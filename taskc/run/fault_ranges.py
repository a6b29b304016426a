"""The fault ranges file of a campaign (``version: 1``) and the seeded draw of one trial's faults.

A campaign (``taskc campaign``) runs many trials; each draws its faults from ranges::

    version: 1
    ranges:
      object_pose_error: {offset_m: [0, 0.02], rotation_deg: [0, 15]}
      slip: {offset_m: [0, 0.015], rotation_deg: [0, 10]}
      joint_offset: {offset_rad: [0, 0.02]}
      vision_noise: {position_m: [0, 0.002], angle_deg: [0, 1]}
      vision_latency: {latency_s: [0, 0.1]}
      vision_dropout: {probability: [0, 0.3]}

Every range ``[low, high]`` bounds a **magnitude** (``0 <= low <= high``); its direction or
sign is drawn too. A type left out draws no fault of that type. Without a file the ranges
above are used (:data:`DEFAULT_RANGES`, the paper-experiment issue's). The file is loaded
with the faults file's machinery (YAML positions, strict pydantic models, every problem a
``file:line:col`` issue), see :mod:`taskc.run.faults`.

What one trial draws (:func:`draw_faults`), magnitudes uniform in their range:

* ``object_pose_error``, for every object of the spec: an offset in the **world xy plane**
  (uniform direction) and a turn about the **world z** axis (random sign). An object resting
  on a table stays resting on it: a vertical offset or a tilt is not a pose it can be found in.
* ``slip``, of the object of the plan's first grasp, once that grasp has closed: an offset
  along the **gripper x** axis and a turn about the **gripper y** axis (random signs). A box
  held between two flat pads slides along the pads (gripper x, across the closing axis y
  is impossible: the fingers are there) and turns about the pads' normal (gripper y, the
  closing axis); a turn about x or z would lift it off a pad.
* ``joint_offset``, for every revolute or continuous joint of every robot: a calibration error
  of random sign.
* ``vision_noise`` (standard deviations ``position_m``, ``angle_deg``), ``vision_latency``,
  ``vision_dropout`` (the whole run): one fault each, for every camera.

The draw of trial ``i`` in a campaign of seed ``s`` uses only
``numpy.random.default_rng([s, i])``, in the fixed order above, so it is the same whatever
the executor, the worker or the order trials finish in.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError

from taskc.errors import SpecError, SpecIssue
from taskc.spec.loader import read_yaml_text
from taskc.spec.messages import show, validation_issues
from taskc.spec.schema import DRAFT_07, _to_draft_07
from taskc.spec.yamlsource import SourceMap, parse_yaml

RANGES_SCHEMA_FILENAME = "taskc-fault-ranges.schema.json"


def _ordered(bounds: list[float]) -> list[float]:
    if bounds[0] < 0:
        raise ValueError(f"a range bounds a magnitude: its low end must be >= 0, got {bounds[0]:g}")
    if bounds[0] > bounds[1]:
        raise ValueError(f"the range's low end {bounds[0]:g} is above its high end {bounds[1]:g}")
    return bounds


#: ``[low, high]``, a magnitude's bounds.
Range = Annotated[
    list[float],
    Field(min_length=2, max_length=2, description="[low, high], 0 <= low <= high."),
    AfterValidator(_ordered),
]


class _Ranges(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class PoseRange(_Ranges):
    """An object pose error or a slip: the offset's length (m), the turn's angle (deg)."""

    offset_m: Range = Field(default_factory=lambda: [0.0, 0.0])
    rotation_deg: Range = Field(default_factory=lambda: [0.0, 0.0])


class JointOffsetRange(_Ranges):
    """A joint calibration error's magnitude (rad), for every revolute joint."""

    offset_rad: Range


class VisionNoiseRange(_Ranges):
    """The standard deviations of the tag pose noise (m, deg)."""

    position_m: Range = Field(default_factory=lambda: [0.0, 0.0])
    angle_deg: Range = Field(default_factory=lambda: [0.0, 0.0])


class VisionLatencyRange(_Ranges):
    latency_s: Range


class VisionDropoutRange(_Ranges):
    probability: Annotated[Range, AfterValidator(lambda b: _at_most_one(b))]


def _at_most_one(bounds: list[float]) -> list[float]:
    if bounds[1] > 1:
        raise ValueError(f"a probability is at most 1, got {bounds[1]:g}")
    return bounds


class RangesByType(_Ranges):
    """The range of each field, per fault type (a type left out draws no fault)."""

    object_pose_error: PoseRange | None = None
    slip: PoseRange | None = None
    joint_offset: JointOffsetRange | None = None
    vision_noise: VisionNoiseRange | None = None
    vision_latency: VisionLatencyRange | None = None
    vision_dropout: VisionDropoutRange | None = None


class FaultRangesFile(_Ranges):
    """A whole fault ranges file."""

    version: Literal[1] = Field(description="Fault ranges file format version.")
    ranges: RangesByType


DEFAULT_RANGES = FaultRangesFile(
    version=1,
    ranges=RangesByType(
        object_pose_error=PoseRange(offset_m=[0.0, 0.02], rotation_deg=[0.0, 15.0]),
        slip=PoseRange(offset_m=[0.0, 0.015], rotation_deg=[0.0, 10.0]),
        joint_offset=JointOffsetRange(offset_rad=[0.0, 0.02]),
        vision_noise=VisionNoiseRange(position_m=[0.0, 0.002], angle_deg=[0.0, 1.0]),
        vision_latency=VisionLatencyRange(latency_s=[0.0, 0.1]),
        vision_dropout=VisionDropoutRange(probability=[0.0, 0.3]),
    ),
)

EXAMPLE_HINT = (
    "for example `version: 1` then `ranges: {object_pose_error: {offset_m: [0, 0.02], "
    "rotation_deg: [0, 15]}}`"
)


def load_ranges(path: str | Path) -> FaultRangesFile:
    """Read and validate the fault ranges file at ``path``; :class:`SpecError` lists every problem."""
    path = Path(path)
    return load_ranges_text(read_yaml_text(path, "a fault ranges file"), file=str(path))


def load_ranges_text(text: str, file: str) -> FaultRangesFile:
    """Validate fault ranges ``text`` (issues name ``file``)."""
    parsed = parse_yaml(text, file)
    if parsed.issues:
        raise SpecError(issues=list(parsed.issues))
    if not isinstance(parsed.data, dict):
        message = f"a fault ranges file must be a mapping (`version:`, `ranges:`), got {show(parsed.data)}"
        raise SpecError(issues=[SpecIssue(file, 1, 1, "", message, hint=EXAMPLE_HINT)])
    try:
        return FaultRangesFile.model_validate(parsed.data, strict=True)
    except ValidationError as error:
        source_map: SourceMap = parsed.source_map
        raise SpecError(
            issues=validation_issues(error, FaultRangesFile, parsed.data, source_map, file)
        ) from None


def ranges_json_schema() -> dict:
    """The draft-07 JSON Schema of a fault ranges file."""
    schema = _to_draft_07(FaultRangesFile.model_json_schema(mode="validation"))
    schema.pop("title", None)
    return {"$schema": DRAFT_07, "title": "taskc fault ranges file (campaigns)", **schema}


def ranges_schema_text() -> str:
    """The schema as written to disk (stable key order, trailing newline)."""
    return json.dumps(ranges_json_schema(), indent=2, ensure_ascii=False) + "\n"


# --------------------------------------------------------------------------- the draw


@dataclass(frozen=True)
class DrawTargets:
    """What a trial's faults act on: the spec's objects, its revolute joints (scoped names),
    and the object of the plan's first grasp (None: the plan grasps nothing, no slip)."""

    objects: tuple[str, ...]
    joints: tuple[str, ...]
    first_grasped: str | None


@dataclass
class Draw:
    """One trial's faults (faults-file dicts) and, per fault type, its size in [0, 1]: the mean
    over the type's fields of magnitude / range high end (0 where the high end is 0)."""

    faults: list[dict] = field(default_factory=list)
    sizes: dict[str, float] = field(default_factory=dict)

    @property
    def size(self) -> float:
        """The trial's fault size: the mean of its types' sizes (0 without faults)."""
        return float(np.mean(list(self.sizes.values()))) if self.sizes else 0.0


def _magnitude(rng: np.random.Generator, bounds: list[float]) -> tuple[float, float]:
    """A magnitude uniform in ``bounds`` and its fraction of the high end."""
    value = float(rng.uniform(bounds[0], bounds[1]))
    return value, value / bounds[1] if bounds[1] > 0 else 0.0


def _sign(rng: np.random.Generator) -> float:
    return 1.0 if rng.random() < 0.5 else -1.0


def _pose_errors(rng, spec: PoseRange, objects) -> tuple[list[dict], list[float]]:
    faults, fractions = [], []
    for name in objects:
        length, f_length = _magnitude(rng, spec.offset_m)
        heading = rng.uniform(0.0, 2.0 * np.pi)
        angle, f_angle = _magnitude(rng, spec.rotation_deg)
        faults.append({"type": "object_pose_error", "object": name,
                       "offset_m": [length * np.cos(heading), length * np.sin(heading), 0.0],
                       "rotation_deg": [0.0, 0.0, _sign(rng) * angle]})
        fractions += [f_length, f_angle]
    return faults, fractions


def _slip(rng, spec: PoseRange, obj: str) -> tuple[dict, list[float]]:
    length, f_length = _magnitude(rng, spec.offset_m)
    offset = _sign(rng) * length
    angle, f_angle = _magnitude(rng, spec.rotation_deg)
    fault = {"type": "slip", "object": obj, "after": "first_grasp", "offset_m": [offset, 0.0, 0.0],
             "rotation_deg": [0.0, _sign(rng) * angle, 0.0]}
    return fault, [f_length, f_angle]


def draw_faults(ranges: FaultRangesFile, targets: DrawTargets, seed: int, trial: int) -> Draw:
    """The faults of trial ``trial`` of a campaign seeded ``seed`` (module docstring)."""
    rng = np.random.default_rng([seed, trial])
    r = ranges.ranges
    draw = Draw()
    if r.object_pose_error is not None and targets.objects:
        faults, fractions = _pose_errors(rng, r.object_pose_error, targets.objects)
        draw.faults += faults
        draw.sizes["object_pose_error"] = float(np.mean(fractions))
    if r.slip is not None and targets.first_grasped is not None:
        fault, fractions = _slip(rng, r.slip, targets.first_grasped)
        draw.faults.append(fault)
        draw.sizes["slip"] = float(np.mean(fractions))
    if r.joint_offset is not None and targets.joints:
        fractions = []
        for joint in targets.joints:
            value, fraction = _magnitude(rng, r.joint_offset.offset_rad)
            draw.faults.append({"type": "joint_offset", "joint": joint, "offset_rad": _sign(rng) * value})
            fractions.append(fraction)
        draw.sizes["joint_offset"] = float(np.mean(fractions))
    if r.vision_noise is not None:
        position, f_position = _magnitude(rng, r.vision_noise.position_m)
        angle, f_angle = _magnitude(rng, r.vision_noise.angle_deg)
        draw.faults.append({"type": "vision_noise", "position_m": position, "angle_deg": angle})
        draw.sizes["vision_noise"] = (f_position + f_angle) / 2
    if r.vision_latency is not None:
        latency, fraction = _magnitude(rng, r.vision_latency.latency_s)
        draw.faults.append({"type": "vision_latency", "latency_s": latency})
        draw.sizes["vision_latency"] = fraction
    if r.vision_dropout is not None:
        probability, fraction = _magnitude(rng, r.vision_dropout.probability)
        draw.faults.append({"type": "vision_dropout", "probability": probability})
        draw.sizes["vision_dropout"] = fraction
    return draw
