"""Typed artifacts: the one reader of plans and of bundles refuses malformed files, naming file and field.

A real plan (the built-in example, seed 0, from the session's ``real_plans``) and the bundle
compiled from it are written to disk; each case corrupts the FILE (its raw JSON, or a data file
of the bundle, re-hashed in the manifest so that only the corruption is wrong), as a damaged or
hand-edited file would be. ``read_plan`` / ``load_bundle`` must raise an
:class:`~taskc.errors.ArtifactError` naming the file and the dotted field, never a
``TypeError`` / ``KeyError``; hypothesis replaces random parts of both files by random JSON.
Every real plan and bundle validates against the published draft-07 JSON Schemas, and a plan
read back writes the same bytes.
"""

from __future__ import annotations

import hashlib
import io
import json
import shutil
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from taskc.control import compile_bundle, load_bundle, write_bundle
from taskc.control.bundle import MANIFEST, RelativePoseTask, manifest_text, read_manifest
from taskc.errors import ArtifactError
from taskc.plan.artifact import dumps, read_plan, write_plan

ROOT = Path(__file__).resolve().parent.parent
SCHEMAS = ROOT / "taskc" / "data" / "schemas"
EXAMPLE = "panda_pick_place"


def _schema(name: str) -> jsonschema.Draft7Validator:
    schema = json.loads((SCHEMAS / name).read_text())
    assert schema["$schema"] == "http://json-schema.org/draft-07/schema#"
    jsonschema.Draft7Validator.check_schema(schema)
    return jsonschema.Draft7Validator(schema)


PLAN_SCHEMA = _schema("taskc-plan.schema.json")
BUNDLE_SCHEMA = _schema("taskc-bundle.schema.json")


def _real(real_plans, name):
    if real_plans.get(name) is None:
        pytest.fail(f"the planner found no plan for {name} with seed 0")
    return real_plans[name]


@pytest.fixture(scope="module")
def artifacts(real_plans, tmp_path_factory):
    """spec name -> (plan file, bundle directory) of every example, written once."""
    out = {}
    directory = tmp_path_factory.mktemp("artifacts")
    for name in sorted(real_plans):
        world, graph, plan = _real(real_plans, name)
        plan_path = write_plan(directory / f"{name}.plan.json", plan)
        bundle = write_bundle(compile_bundle(plan, graph, world=world), directory / f"{name}.bundle")
        out[name] = plan_path, bundle
    return out


@pytest.fixture(scope="module")
def plan_document(artifacts) -> dict:
    return json.loads(artifacts[EXAMPLE][0].read_text())


@pytest.fixture(scope="module")
def manifest_document(artifacts) -> dict:
    return json.loads((artifacts[EXAMPLE][1] / MANIFEST).read_text())


@pytest.fixture()
def bundle_copy(artifacts, tmp_path) -> Path:
    return Path(shutil.copytree(artifacts[EXAMPLE][1], tmp_path / "bundle"))


def _edited(document: dict, edit) -> dict:
    copy = json.loads(json.dumps(document))
    edit(copy)
    return copy


def _refusal(read, path: Path, where: Path) -> str:
    """The message of the ArtifactError ``read(path)`` raises; it names ``where``."""
    with pytest.raises(ArtifactError) as error:
        read(path)
    message = str(error.value)
    assert str(where) in message, message
    return message


# --------------------------------------------------------------------------- the plan file


def _set(*path):
    """An edit setting ``document[path[0]]...[path[-2]]`` to ``path[-1]``."""
    *keys, value = path

    def edit(document):
        node = document
        for key in keys[:-1]:
            node = node[key]
        node[keys[-1]] = value

    return edit


def _delete(*keys):
    def edit(document):
        node = document
        for key in keys[:-1]:
            node = node[key]
        del node[keys[-1]]

    return edit


def _pop_last(*keys):
    def edit(document):
        node = document
        for key in keys:
            node = node[key]
        node.pop()

    return edit


# (case, edit of the file's JSON, the field the message names, what it says, the schema refuses it too)
PLAN_CASES = [
    ("segments is a number", _set("segments", 5), "segments", "valid list", True),
    ("a string where a number is", _set("segments", 0, "t_start", "soon"), "segments[0].t_start",
     "valid number", True),
    ("a numeric string where a number is", _set("segments", 0, "t_end", "0.5"), "segments[0].t_end",
     "valid number", True),
    ("a boolean where a number is", _set("segments", 1, "duration_s", True), "segments[1].duration_s",
     "valid number", True),
    ("a string inside a configuration", _set("junctions", 0, "q", 2, "0.1"), "junctions[0].q", "number",
     True),
    ("a boolean inside a trajectory", _set("segments", 0, "q", 1, 0, False), "segments[0].q", "number",
     True),
    ("a float where an integer is", _set("seed", 0.5), "seed", "valid integer", True),
    ("a missing required key", _delete("segments", 0, "kind"), "segments[0].kind", "Field required", True),
    ("a missing array", _delete("segments", 1, "times"), "segments[1].times", "Field required", True),
    ("an unknown key", _set("segments", 0, "colour", "red"), "segments[0].colour", "Extra inputs", True),
    ("an unknown transition kind", _set("segments", 0, "kind", "teleport"), "segments[0].kind",
     "'grasp', 'release', 'lift', 'put', 'loop' or 'other'", True),
    ("a wrong-length row", _pop_last("segments", 0, "q", 1), "segments[0].q", "equal length", False),
    ("a piece of three indices", _set("segments", 0, "pieces", 0, [0, 1, 2]), "segments[0].pieces[0]",
     "at most 2 items", True),
    ("fewer rows than times", _pop_last("segments", 2, "v"), "segments[2]", "q rows and", False),
]


@pytest.mark.parametrize(("edit", "field", "says", "schema_refuses"), [c[1:] for c in PLAN_CASES],
                         ids=[c[0] for c in PLAN_CASES])
def test_malformed_plan_field_is_an_artifact_error_naming_it(plan_document, tmp_path, edit, field, says,
                                                             schema_refuses):
    document = _edited(plan_document, edit)
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(document))
    message = _refusal(read_plan, path, path)
    assert f"`{field}`: " in message and says in message, message
    assert "malformed plan file" in message and "re-run `taskc plan`" in message
    # The published schema and the reader agree where the schema can say it.
    assert PLAN_SCHEMA.is_valid(document) is not schema_refuses


def test_plan_rows_of_the_wrong_width_name_the_segment(plan_document, tmp_path):
    """Every row one value short: each row is well formed, the layout is not (q_names says 1 more)."""
    def edit(document):
        for row in document["segments"][3]["q"]:
            row.pop()

    path = tmp_path / "plan.json"
    path.write_text(json.dumps(_edited(plan_document, edit)))
    message = _refusal(read_plan, path, path)
    assert "segment 3 has rows of width" in message and "q_names has" in message, message


# --------------------------------------------------------------------------- the bundle


def _first_task(document: dict, held: bool) -> tuple[int, int]:
    """(segment, task) indices of the manifest's first relative-pose task (``held``: on a held object)."""
    for k, segment in enumerate(document["segments"]):
        for i, task in enumerate(segment["tasks"]):
            if task["type"] == "relative_pose" and (not held or task["frame_b"]["kind"] == "held"):
                return k, i
    pytest.fail(f"the bundle has no relative-pose task{' on a held object' if held else ''}")


def _in_task(edit, *path, held: bool = False):
    """``edit(*path)`` applied inside the first relative-pose task (``held``: on a held object)."""
    def apply(document):
        k, i = _first_task(document, held)
        edit("segments", k, "tasks", i, *path)(document)

    return apply


def _task_fields(document: dict) -> dict[str, str]:
    """Dotted paths of the tasks :func:`_in_task` edits, by placeholder."""
    return {name: "segments[{}].tasks[{}]".format(*_first_task(document, held))
            for name, held in (("rel", False), ("held", True))}


# (case, edit of manifest.json, field named ({rel}, {held}: the tasks _in_task edits), says, schema refuses)
BUNDLE_CASES = [
    ("segments is a number", _set("segments", 5), "segments", "valid list", True),
    ("a base pose of 6 numbers", _pop_last("robots", 0, "base_pose"), "robots[0].base_pose",
     "expected 7 numbers, got 6", True),
    ("a surface placement of 6 numbers", _pop_last("surfaces", "env/table_top", "placement"),
     "surfaces.env/table_top.placement", "expected 7 numbers, got 6", True),
    ("a held grasp of 6 numbers", _in_task(_pop_last, "frame_b", "T_gripper_b", held=True),
     "{held}.relative_pose.frame_b.T_gripper_b", "expected 7 numbers, got 6", True),
    ("a string where a number is", _set("control", "rate_hz", "fast"), "control.rate_hz", "valid number",
     True),
    ("a numeric string where a number is", _set("segments", 0, "duration_s", "1.5"),
     "segments[0].duration_s", "valid number", True),
    ("a string inside a pose", _set("robots", 0, "base_pose", 6, "1"), "robots[0].base_pose", "number",
     True),
    ("a missing required key", _delete("segments", 0, "ticks"), "segments[0].ticks", "Field required", True),
    ("an unknown task type", _in_task(_set, "type", "telekinesis"), "{rel}", "Input tag 'telekinesis'",
     True),
    ("a task without a type", _delete("segments", 0, "tasks", 0, "type"), "segments[0].tasks[0]",
     "discriminator 'type'", True),
    ("an unknown reference kind", _in_task(_set, "reference", "kind", "guessed"),
     "{rel}.relative_pose.reference", "Input tag 'guessed'", True),
    ("an unknown priority", _set("segments", 0, "tasks", 1, "priority", "urgent"),
     "segments[0].tasks[1].joint_limits.priority", "'hard', 'scaled' or 'soft'", True),
    ("an object slice of three numbers", _set("objects", 0, "q_slice", [9, 16, 17]), "objects[0].q_slice",
     "at most 2 items", True),
]


@pytest.mark.parametrize(("edit", "field", "says", "schema_refuses"), [c[1:] for c in BUNDLE_CASES],
                         ids=[c[0] for c in BUNDLE_CASES])
def test_malformed_manifest_field_is_an_artifact_error_naming_it(manifest_document, bundle_copy, edit,
                                                                 field, says, schema_refuses):
    document = _edited(manifest_document, edit)
    (bundle_copy / MANIFEST).write_text(json.dumps(document))
    message = _refusal(load_bundle, bundle_copy, bundle_copy / MANIFEST)
    field = field.format(**_task_fields(manifest_document))
    assert f"`{field}`: " in message and says in message, message
    assert "malformed bundle manifest" in message and "recompile the plan" in message
    assert BUNDLE_SCHEMA.is_valid(document) is not schema_refuses


def _rewrite_data_file(bundle: Path, name: str, change) -> None:
    """Apply ``change`` to the arrays of data file ``name`` and re-hash it in the manifest.

    Size, sha256 and array list in the manifest then match the new file: only what ``change``
    did is wrong.
    """
    path = bundle / name
    with np.load(path) as npz:
        arrays = {key: npz[key] for key in npz.files}
    change(arrays)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    data = buffer.getvalue()
    path.write_bytes(data)
    manifest = json.loads((bundle / MANIFEST).read_text())
    manifest["files"][name] = {"sha256": hashlib.sha256(data).hexdigest(), "bytes": len(data),
                               "arrays": sorted(arrays)}
    (bundle / MANIFEST).write_text(json.dumps(manifest))


def _relative_task(bundle: Path):
    """(segment, its first relative-pose task) of the bundle."""
    manifest = read_manifest(bundle)
    for segment in manifest.segments:
        for task in segment.tasks:
            if isinstance(task, RelativePoseTask):
                return segment, task
    pytest.fail("the bundle has no relative-pose task")


def test_missing_reference_array_is_named(bundle_copy):
    segment, task = _relative_task(bundle_copy)
    key = task.reference.key
    _rewrite_data_file(bundle_copy, segment.data, lambda arrays: arrays.pop(key))
    message = _refusal(load_bundle, bundle_copy, bundle_copy)
    assert f"segments[{segment.index}] (data file {segment.data}): lacks the array `{key}`" in message, message


def test_reference_array_of_the_wrong_shape_is_named(bundle_copy):
    segment, task = _relative_task(bundle_copy)
    key = task.reference.key

    def drop_a_column(arrays):
        arrays[key] = arrays[key][:, :6]  # poses of 6 numbers

    _rewrite_data_file(bundle_copy, segment.data, drop_a_column)
    message = _refusal(load_bundle, bundle_copy, bundle_copy)
    assert f"segments[{segment.index}]" in message and f"array `{key}` has shape" in message, message
    assert f"expected ({segment.ticks}, 7)" in message


def test_non_finite_array_is_named(bundle_copy):
    segment, _ = _relative_task(bundle_copy)

    def poison(arrays):
        arrays["q"] = arrays["q"].copy()
        arrays["q"][1, 0] = np.nan

    _rewrite_data_file(bundle_copy, segment.data, poison)
    message = _refusal(load_bundle, bundle_copy, bundle_copy)
    assert f"segments[{segment.index}]" in message and "array `q` is not finite floats" in message


# --------------------------------------------------------------------------- random corruption

JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**20), 10**20) | st.floats() | st.text(max_size=6),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=8,
)


@st.composite
def _mutations(draw, document):
    """(path of keys into ``document``, "delete" or "replace", the new value)."""
    node, path = document, []
    while isinstance(node, (dict, list)) and node:
        keys = list(node) if isinstance(node, dict) else range(len(node))
        key = draw(st.sampled_from(keys))
        path.append(key)
        node = node[key]
        if isinstance(node, (dict, list)) and draw(st.integers(0, 3)) == 0:
            break  # replace a whole sub-tree
    operation = draw(st.sampled_from(["replace", "replace", "delete"]))
    return path, operation, draw(JSON_VALUES)


def _apply(document, mutation) -> None:
    path, operation, value = mutation
    parent = document
    for key in path[:-1]:
        parent = parent[key]
    if operation == "delete":
        del parent[path[-1]]
    else:
        parent[path[-1]] = value


def _read_mutated(text: str, data, write, read, where: Path, schema) -> None:
    """The file ``text`` with a random part replaced or deleted is refused with an ArtifactError naming
    ``where``, or read; then the published schema accepts it too."""
    document = json.loads(text)
    mutation = data.draw(_mutations(document), label="mutation")
    _apply(document, mutation)
    write(json.dumps(document))
    try:
        read()
    except ArtifactError as error:
        assert str(where) in str(error), str(error)
    else:
        assert schema.is_valid(document), f"read a file its schema refuses: {mutation}"


class _Original(str):
    """The text of a real artifact file (shown by its name when hypothesis reports a case)."""

    def __new__(cls, text: str, name: str):
        original = super().__new__(cls, text)
        original.name = name
        return original

    def __repr__(self) -> str:
        return f"<the text of {self.name}>"


@pytest.fixture(scope="module")
def fuzz_plan(artifacts, tmp_path_factory):
    """The real plan with every segment cut to its first 3 samples, so that the examples spend their
    time on the structure (every field is still there), not on 20 000 floats; it still reads."""
    source = artifacts[EXAMPLE][0]
    document = json.loads(source.read_text())
    for segment in document["segments"]:
        for key in ("times", "q", "v"):
            del segment[key][3:]
    path = tmp_path_factory.mktemp("fuzz_plan") / "plan.json"
    path.write_text(json.dumps(document))
    assert read_plan(path).segments[-1].q.shape == (3, len(document["q_names"]))
    return _Original(path.read_text(), source.name), path


@pytest.fixture(scope="module")
def fuzz_bundle(artifacts, tmp_path_factory):
    bundle = Path(shutil.copytree(artifacts[EXAMPLE][1], tmp_path_factory.mktemp("fuzz") / "bundle"))
    return _Original((bundle / MANIFEST).read_text(), f"{EXAMPLE} {MANIFEST}"), bundle


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_random_plan_corruption_is_an_artifact_error_or_a_valid_plan(fuzz_plan, data):
    text, path = fuzz_plan
    _read_mutated(text, data, path.write_text, lambda: read_plan(path), path, PLAN_SCHEMA)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_random_manifest_corruption_is_an_artifact_error_or_a_valid_bundle(fuzz_bundle, data):
    text, bundle = fuzz_bundle
    _read_mutated(text, data, (bundle / MANIFEST).write_text, lambda: load_bundle(bundle), bundle,
                  BUNDLE_SCHEMA)


# --------------------------------------------------------------------------- schemas and round trips


@pytest.mark.parametrize("name", sorted(p.stem for p in (ROOT / "specs").glob("*.yaml")))
def test_real_plan_and_bundle_match_their_schemas(artifacts, name):
    plan_path, bundle = artifacts[name]
    PLAN_SCHEMA.validate(json.loads(plan_path.read_text()))
    BUNDLE_SCHEMA.validate(json.loads((bundle / MANIFEST).read_text()))


@pytest.mark.parametrize("name", sorted(p.stem for p in (ROOT / "specs").glob("*.yaml")))
def test_plan_and_manifest_read_back_write_the_same_bytes(artifacts, real_plans, name, tmp_path):
    plan_path, bundle = artifacts[name]
    _, _, plan = _real(real_plans, name)
    again = write_plan(tmp_path / "again.json", read_plan(plan_path))
    assert again.read_bytes() == plan_path.read_bytes()
    assert dumps(read_plan(again)) == dumps(plan)
    assert read_plan(plan_path).content_sha256() == plan.content_sha256()
    assert manifest_text(read_manifest(bundle)) == (bundle / MANIFEST).read_text()


def test_deeply_nested_json_is_an_artifact_error(tmp_path, bundle_copy):
    """json.loads raises RecursionError on 100 000 nested arrays: the readers turn it into their error."""
    deep = '{"format": "taskc-plan", "version": 1, "segments": ' + "[" * 100_000 + "]" * 100_000 + "}"
    path = tmp_path / "deep.json"
    path.write_text(deep)
    assert "nested too deeply" in _refusal(read_plan, path, path)
    (bundle_copy / MANIFEST).write_text(deep.replace("taskc-plan", "taskc-bundle"))
    assert "nested too deeply" in _refusal(load_bundle, bundle_copy, bundle_copy / MANIFEST)


def test_a_boolean_is_not_an_integer_literal(plan_document, manifest_document, tmp_path, bundle_copy):
    """pydantic takes ``true`` for the literal 1 even when strict; the schema does not, nor may the readers."""
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(_edited(plan_document, _set("version", True))))
    assert "plan file version True is not supported" in _refusal(read_plan, path, path)
    document = _edited(manifest_document, _set("segments", 0, "tasks", 0, "level", True))
    assert not BUNDLE_SCHEMA.is_valid(document)
    (bundle_copy / MANIFEST).write_text(json.dumps(document))
    message = _refusal(load_bundle, bundle_copy, bundle_copy / MANIFEST)
    assert "`segments[0].tasks[0].fixed_base.level`: expected an integer, got true" in message, message
