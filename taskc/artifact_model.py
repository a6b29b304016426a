"""The typed floor of every taskc artifact: frozen pydantic models, numeric array fields, one parser.

Plans (:mod:`taskc.plan.artifact`) and bundles (:mod:`taskc.control.bundle`) are
declared as subclasses of :class:`ArtifactModel`. Reading one is
:func:`parse_artifact`: the JSON document is validated field by field and any
malformed content (``"segments": 5``, a pose of 6 numbers, a missing array, a
string where a number belongs) becomes one :class:`~taskc.errors.ArtifactError`
naming the file and the dotted field (``segments[3].q[12]``), never a
``TypeError`` or ``KeyError`` deeper in a consumer. The JSON Schemas in
``schemas/`` are generated from the same models (:func:`artifact_json_schema`).

Array fields hold numpy arrays in memory and lists in JSON:

* :data:`Vector` — a 1-D array of finite floats;
* :data:`Matrix` — a 2-D array of finite floats (rows of equal length);
* :data:`Pose` — a placement as 7 finite floats ``(x, y, z, qx, qy, qz, qw)``, the
  order of ``pin.SE3ToXYZQUAT`` (translation in metres, unit quaternion x-y-z-w).

Pairs (:data:`IntPair`, :data:`NamePair`) are tuples in memory and 2-item arrays in JSON.
A file is validated strictly (a string or a boolean where a number belongs is refused,
not converted, as the JSON Schema refuses it); models built in memory are validated as
usual.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    PlainSerializer,
    ValidationError,
    WithJsonSchema,
)

from taskc.errors import ArtifactError


class ArtifactModel(BaseModel):
    """Base of artifact types: immutable, unknown keys refused, numpy arrays allowed as fields."""

    model_config = ConfigDict(frozen=True, extra="forbid", arbitrary_types_allowed=True,
                              populate_by_name=True, allow_inf_nan=False)


_JSON_NUMBERS = frozenset({int, float})


def _numbers_only(value: Any) -> bool:
    """Whether the array or (nested) list ``value`` holds numbers only: no boolean, string or null.

    ``np.array(value, dtype=float)`` would convert ``"0.5"`` and ``true`` and turn null into NaN.
    """
    if isinstance(value, np.ndarray):
        return value.dtype.kind in "iuf"
    if not isinstance(value, (list, tuple)):
        return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    if {type(v) for v in value} <= _JSON_NUMBERS:  # the common case, a row read from JSON
        return True
    return all(_numbers_only(v) for v in value)


def _finite_array(value: Any, ndim: int, width: int | None = None) -> np.ndarray:
    if isinstance(value, (str, bytes, dict)) or np.isscalar(value):
        raise ValueError(f"expected a {'list' if ndim == 1 else 'list of lists'} of numbers, "
                         f"got {type(value).__name__}")
    if not _numbers_only(value):
        raise ValueError("holds a value that is not a number (a string, a boolean or null)")
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"expected {'a list' if ndim == 1 else 'rows'} of numbers of equal length") from None
    if array.ndim != ndim:
        raise ValueError(f"expected a {ndim}-D array of numbers, got {array.ndim}-D (shape {array.shape})")
    if width is not None and array.shape[-1] != width:
        raise ValueError(f"expected {width} numbers, got {array.shape[-1]}")
    if not np.all(np.isfinite(array)):
        raise ValueError("holds a NaN or an infinity")
    array.setflags(write=False)
    return array


def _list(array: np.ndarray) -> list:
    return array.tolist()


Vector = Annotated[
    np.ndarray,
    BeforeValidator(lambda v: _finite_array(v, 1)),
    PlainSerializer(_list, return_type=list),
    WithJsonSchema({"type": "array", "items": {"type": "number"}}),
]
Matrix = Annotated[
    np.ndarray,
    BeforeValidator(lambda v: _finite_array(v, 2)),
    PlainSerializer(_list, return_type=list),
    WithJsonSchema({"type": "array", "items": {"type": "array", "items": {"type": "number"}}}),
]
Pose = Annotated[
    np.ndarray,
    BeforeValidator(lambda v: _finite_array(v, 1, 7)),
    PlainSerializer(_list, return_type=list),
    WithJsonSchema({"type": "array", "items": {"type": "number"}, "minItems": 7, "maxItems": 7,
                    "description": "x, y, z (m), qx, qy, qz, qw"}),
]
def _refuse_bool(value: Any) -> Any:
    if isinstance(value, bool):  # a ValueError, the error pydantic reports as invalid input
        raise ValueError(f"expected an integer, got {str(value).lower()}")  # noqa: TRY004
    return value


#: On an integer ``Literal``: pydantic takes ``true`` for 1 there, even when strict.
NotBool = BeforeValidator(_refuse_bool)


def _tuple_from_list(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


IntPair = Annotated[tuple[int, int], BeforeValidator(_tuple_from_list)]
NamePair = Annotated[tuple[str, str], BeforeValidator(_tuple_from_list)]
PoseSeries = Annotated[
    np.ndarray,
    BeforeValidator(lambda v: _finite_array(v, 2, 7)),
    PlainSerializer(_list, return_type=list),
    WithJsonSchema({"type": "array", "items": {"type": "array", "items": {"type": "number"},
                                               "minItems": 7, "maxItems": 7}}),
]


def field_path(location: tuple) -> str:
    """``("segments", 3, "q")`` -> ``segments[3].q``."""
    text = ""
    for part in location:
        if isinstance(part, int):
            text += f"[{part}]"
        elif part.startswith(("function-", "tagged-union")):
            continue
        else:
            text += ("." if text else "") + str(part)
    return text or "(top level)"


def parse_artifact(model: type[ArtifactModel], document: Any, path: str | Path, what: str, remedy: str):
    """``model`` validated from the JSON ``document`` read from ``path``; :class:`ArtifactError` if malformed.

    Validation is strict: a string or a boolean where a number belongs (``"0.5"``, ``true``;
    the JSON Schema refuses them too) and a float where an integer belongs (``2.0``) are
    refused, not converted. The message names the file, the first few offending fields and
    ``remedy``.
    """
    try:
        return model.model_validate(document, strict=True)
    except ValidationError as error:
        problems = []
        for issue in error.errors()[:3]:
            message = issue["msg"].removeprefix("Value error, ")
            problems.append(f"`{field_path(issue['loc'])}`: {message}")
        more = error.error_count() - len(problems)
        extra = f" (and {more} more)" if more > 0 else ""
        raise ArtifactError(f"{path}: malformed {what}: {'; '.join(problems)}{extra}; {remedy}") from None


def artifact_json_schema(model: type[ArtifactModel], title: str) -> dict:
    """The draft-07 JSON Schema of ``model`` (as the spec schema: ``$defs`` become ``definitions``)."""
    from taskc.spec.schema import DRAFT_07, _to_draft_07

    schema = _to_draft_07(model.model_json_schema(mode="serialization", by_alias=True))
    schema.pop("title", None)
    return {"$schema": DRAFT_07, "title": title, **schema}


def schema_text_of(model: type[ArtifactModel], title: str) -> str:
    return json.dumps(artifact_json_schema(model, title), indent=2, ensure_ascii=False) + "\n"
