"""The JSON Schema of spec files, generated from the pydantic models.

Written to ``taskc/data/schemas/taskc-spec.schema.json`` (package data, also reached as
``schemas/`` in a checkout) by ``taskc schema`` and kept in sync by a test. It is
draft-07 (what yaml-language-server and most editors support): pydantic's ``$defs``
become ``definitions``.
"""

from __future__ import annotations

import json
from pathlib import Path

from taskc.data import schemas_dir
from taskc.spec.models import Spec

SCHEMA_FILENAME = "taskc-spec.schema.json"
DRAFT_07 = "http://json-schema.org/draft-07/schema#"


def spec_json_schema() -> dict:
    """The draft-07 JSON Schema of a spec file."""
    schema = _to_draft_07(Spec.model_json_schema(mode="validation"))
    schema.pop("title", None)
    return {
        "$schema": DRAFT_07,
        "title": "taskc spec",
        **schema,
    }


def spec_schema_path() -> Path:
    """Absolute path of the spec schema shipped with this taskc: a ``$schema`` that resolves anywhere."""
    return schemas_dir() / SCHEMA_FILENAME


def schema_text() -> str:
    """The schema as it is written to disk (stable key order, trailing newline)."""
    return json.dumps(spec_json_schema(), indent=2, ensure_ascii=False) + "\n"


def _to_draft_07(node: object) -> object:
    """Rename ``$defs`` to ``definitions`` and rewrite every reference to it.

    Draft-07 ignores the siblings of a ``$ref``, so a reference that carries a
    description or default is wrapped in ``allOf`` to keep them visible to editors.
    """
    if isinstance(node, dict):
        converted = {("definitions" if key == "$defs" else key): _to_draft_07(value)
                     for key, value in node.items()}
        if "$ref" in converted and len(converted) > 1:
            converted["allOf"] = [{"$ref": converted.pop("$ref")}]
        return converted
    if isinstance(node, list):
        return [_to_draft_07(item) for item in node]
    if isinstance(node, str) and node.startswith("#/$defs/"):
        return "#/definitions/" + node[len("#/$defs/"):]
    return node
