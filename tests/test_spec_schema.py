"""The committed JSON Schema: current, draft-07, and in agreement with the loader on examples."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest
from ruamel.yaml import YAML

from taskc.spec.schema import SCHEMA_FILENAME, schema_text

ROOT = Path(__file__).resolve().parent.parent
COMMITTED = ROOT / "schemas" / SCHEMA_FILENAME
EXAMPLES = sorted((ROOT / "specs").glob("*.yaml"))
CORPUS = ROOT / "tests" / "spec_corpus"


def _validator() -> jsonschema.Draft7Validator:
    return jsonschema.Draft7Validator(json.loads(COMMITTED.read_text()))


def test_committed_schema_is_current():
    assert COMMITTED.read_text() == schema_text(), "schemas/ is stale: run `taskc schema`"


def test_schema_is_valid_draft_07():
    schema = json.loads(COMMITTED.read_text())
    jsonschema.Draft7Validator.check_schema(schema)
    assert schema["$schema"] == "http://json-schema.org/draft-07/schema#"
    assert "$defs" not in COMMITTED.read_text()


@pytest.mark.parametrize("spec", EXAMPLES, ids=lambda p: p.name)
def test_example_specs_match_schema_and_point_to_it(spec):
    text = spec.read_text()
    assert text.splitlines()[0] == "# yaml-language-server: $schema=../schemas/taskc-spec.schema.json"
    errors = list(_validator().iter_errors(YAML(typ="safe").load(text)))
    assert not errors, [e.message for e in errors]


@pytest.mark.parametrize("case", ["unknown_key_typo", "wrong_type_number", "missing_required_key",
                                  "unknown_shape_type", "vector_too_short", "wrong_version"])
def test_schema_rejects_structural_mistakes(case):
    data = YAML(typ="safe").load((CORPUS / f"{case}.yaml").read_text())
    assert list(_validator().iter_errors(data))
