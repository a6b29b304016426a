"""Mutated valid specs: `load_spec` either loads them or raises SpecError with positioned issues.

Never any other exception, and never an issue without a line and column.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from ruamel.yaml import YAML

from taskc.errors import SpecError
from taskc.spec.loader import SpecDocument, load_spec_text

ROOT = Path(__file__).resolve().parent.parent
VALID_SPECS = [
    ROOT / "specs" / "panda_pick_place.yaml",
    ROOT / "specs" / "dual_panda_box_flip.yaml",
    ROOT / "tests" / "spec_corpus" / "valid_base.yaml",
]
TEXTS = {path: path.read_text() for path in VALID_SPECS}
DATA = {path: YAML(typ="safe").load(text) for path, text in TEXTS.items()}

WRONG_VALUES = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 10**30, -1, 0, True, None, "", "abc",
                     "1.5", [], {}, [1, 2], {"type": "cube"}, [[0, 0]], "panda/(", "x" * 200]),
    st.text(max_size=20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**40), max_value=10**40),
)


def _paths(node, prefix=()):
    """Every key/index path inside ``node``."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield prefix + (key,)
            yield from _paths(value, prefix + (key,))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield prefix + (index,)
            yield from _paths(value, prefix + (index,))


def _scalar(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and not math.isfinite(value):
        return ".nan" if math.isnan(value) else (".inf" if value > 0 else "-.inf")
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, dict):
        return "{}"
    if isinstance(value, list):
        return "[]"
    return json.dumps(str(value))


def _flat(value) -> bool:
    items = value.values() if isinstance(value, dict) else value
    return not any(isinstance(item, (dict, list)) and item for item in items)


def _dump(value, indent: str = "") -> str:
    """YAML of plain data as people write it: block style, flow style for flat lists and maps.

    (ruamel's pure-Python dumper is too slow for a fuzz loop.)
    """
    if isinstance(value, (dict, list)) and value and _flat(value):
        if isinstance(value, dict):
            return " {" + ", ".join(f"{_scalar(k)}: {_scalar(v)}" for k, v in value.items()) + "}"
        return " [" + ", ".join(_scalar(v) for v in value) + "]"
    if isinstance(value, dict) and value:
        return "".join(f"\n{indent}{_scalar(k)}:{_dump(v, indent + '  ')}" for k, v in value.items())
    if isinstance(value, list) and value:
        return "".join(f"\n{indent}-{_dump(v, indent + '  ')}" for v in value)
    return " " + _scalar(value)


@st.composite
def mutated_spec(draw):
    """(path the text pretends to come from, mutated text)."""
    spec_path = draw(st.sampled_from(VALID_SPECS))
    text = TEXTS[spec_path]
    kind = draw(st.sampled_from(["delete", "rename", "replace", "truncate", "insert"]))
    if kind == "truncate":
        return spec_path, text[: draw(st.integers(0, len(text)))]
    if kind == "insert":
        at = draw(st.integers(0, len(text)))
        junk = draw(st.sampled_from([":", "-", "[", "{", "\t", "'", "&a", "*a", "!!", "\x00", "  ", "\n  x: 1"]))
        return spec_path, text[:at] + junk + text[at:]
    data = copy.deepcopy(DATA[spec_path])
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(data))
        path = draw(st.sampled_from(paths))
        parent = data
        for part in path[:-1]:
            parent = parent[part]
        last = path[-1]
        if kind == "delete":
            del parent[last]
        elif kind == "rename" and isinstance(parent, dict):
            parent[str(last) + draw(st.sampled_from(["s", "_", "x", ""]))[:1] + "z"] = parent.pop(last)
        else:
            parent[last] = draw(WRONG_VALUES)
    return spec_path, _dump(data).lstrip("\n") + "\n"


def _check_outcome(spec_path: Path, text: str) -> None:
    try:
        document = load_spec_text(text, spec_path)
    except SpecError as error:
        assert error.issues, "SpecError without issues"
        errors = [i for i in error.issues if i.severity == "error"]
        assert errors, "SpecError holding only warnings"
        for issue in error.issues:
            assert issue.line is not None and issue.line >= 1, issue
            assert issue.column is not None and issue.column >= 1, issue
            assert issue.message
            assert issue.format()
        return
    assert isinstance(document, SpecDocument)
    for issue in document.warnings:
        assert issue.severity == "warning" and issue.line is not None


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_spec())
def test_mutated_specs_load_or_report_positioned_issues(case):
    spec_path, text = case
    _check_outcome(spec_path, text)


@settings(max_examples=40, deadline=None)
@given(st.text(max_size=200))
def test_arbitrary_text_never_crashes(text):
    _check_outcome(VALID_SPECS[0], text)
