"""Hints for spec errors: "did you mean ...?" and which keys a mapping accepts.

The keys a mapping accepts are found by walking the pydantic model types along
an error's ``loc`` (through lists, dicts, optionals and the ``shape`` union).
"""

from __future__ import annotations

import difflib
import types
import typing
from typing import Annotated, Literal, Union

from pydantic import BaseModel


def did_you_mean(word: object, candidates: typing.Iterable[str]) -> str | None:
    """``"did you mean `x`?"`` for the closest candidate, or None when nothing is close."""
    candidates = list(candidates)
    matches = difflib.get_close_matches(str(word), candidates, n=1, cutoff=0.6)
    if not matches:
        lowered = {c.lower(): c for c in candidates}
        matches = [lowered[str(word).lower()]] if str(word).lower() in lowered else []
    return f"did you mean `{matches[0]}`?" if matches else None


def model_at(root: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    """The model class that validates the mapping at ``loc`` (None if not a model)."""
    model = _strip(annotation_at(root, loc))
    return model if isinstance(model, type) and issubclass(model, BaseModel) else None


def annotation_at(root: type[BaseModel], loc: tuple) -> object | None:
    """The type annotation that validates the value at ``loc`` (None if ``loc`` leaves the models)."""
    annotation: object = root
    for part in loc:
        annotation = _child(annotation, part)
        if annotation is None:
            return None
    return annotation


def field_names(model: type[BaseModel]) -> list[str]:
    return list(model.model_fields)


def union_members(annotation: object) -> list[object]:
    """Members of a union annotation, nested unions flattened, ``None`` left out.

    An annotation that is no union is its own single member.
    """
    annotation = _unannotate(annotation)
    if typing.get_origin(annotation) not in (Union, types.UnionType):
        return [annotation]
    members: list[object] = []
    for member in typing.get_args(annotation):
        if member is not type(None):
            members += union_members(member)
    return members


def _unannotate(annotation: object) -> object:
    while typing.get_origin(annotation) is Annotated:
        annotation = typing.get_args(annotation)[0]
    return annotation


def _strip(annotation: object) -> object:
    """Remove Annotated and Optional wrappers; a union of several models is kept."""
    members = union_members(annotation)
    return members[0] if len(members) == 1 else _unannotate(annotation)


def _child(annotation: object, part: object) -> object | None:
    """The annotation of item ``part`` (a key, an index or a union tag) inside ``annotation``."""
    annotation = _strip(annotation)
    origin = typing.get_origin(annotation)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        field = annotation.model_fields.get(part) if isinstance(part, str) else None
        return field.annotation if field is not None else None
    if origin is list:
        return typing.get_args(annotation)[0] if isinstance(part, int) else None
    if origin is dict:
        return typing.get_args(annotation)[1]
    if origin in (Union, types.UnionType):
        for member in union_members(annotation):
            if part in tag_values(member):
                return member
    return None


def tag_values(model: object) -> tuple:
    """Values of the ``type`` literal of a shape model (empty for other models)."""
    if not (isinstance(model, type) and issubclass(model, BaseModel)):
        return ()
    field = model.model_fields.get("type")
    if field is None or typing.get_origin(field.annotation) is not Literal:
        return ()
    return typing.get_args(field.annotation)
