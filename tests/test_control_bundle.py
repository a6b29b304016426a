"""Bundles: round trip, refusal of corrupted or foreign bundles, manifest schema, inspect --json, CLI.

The bundle here is compiled from a hand-made trajectory on the real World
(tests/control_synth.py); the replay evidence on real plans is in test_control_replay.py.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from typer.testing import CliRunner

sys.path.insert(0, str(Path(__file__).resolve().parent))
from control_synth import synthetic_plan

from taskc.cli import app
from taskc.cli.compile_commands import bundle_summary
from taskc.control import compile_bundle, load_bundle, write_bundle
from taskc.errors import ArtifactError
from taskc.plan.artifact import spec_reference, write_plan
from taskc.run.placo_stack import SegmentStack, build_placo_robot

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def synth_plan(pick_place_world):
    return synthetic_plan(pick_place_world)


@pytest.fixture(scope="module")
def compiled(synth_plan, pick_place_world):
    return compile_bundle(synth_plan, world=pick_place_world)


@pytest.fixture()
def bundle_dir(compiled, tmp_path):
    return write_bundle(compiled, tmp_path / "bundle")


def test_round_trip(compiled, bundle_dir):
    loaded = load_bundle(bundle_dir)
    segments = [s.model_dump(mode="json", by_alias=True) for s in loaded.manifest.segments]
    assert segments == [s.model_dump(mode="json", by_alias=True) for s in compiled.manifest.segments]
    for name, arrays in compiled.arrays.items():
        assert set(loaded.arrays[name]) == set(arrays)
        for key, value in arrays.items():
            np.testing.assert_array_equal(loaded.arrays[name][key], value)
    assert loaded.manifest.format == "taskc-bundle" and loaded.manifest.version == 1
    assert set(loaded.manifest.files) == set(compiled.arrays)
    assert all(len(info.sha256) == 64 for info in loaded.manifest.files.values())
    # Rewriting in place replaces the bundle atomically.
    write_bundle(compiled, bundle_dir)
    assert load_bundle(bundle_dir).manifest.plan == compiled.manifest.plan
    assert not [p for p in bundle_dir.parent.iterdir() if p.name.startswith(".")]


def test_manifest_matches_schema(bundle_dir):
    schema = json.loads((ROOT / "schemas" / "taskc-bundle.schema.json").read_text())
    jsonschema.validate(json.loads((bundle_dir / "manifest.json").read_text()), schema)


def test_references_sampled_at_control_rate(compiled, synth_plan):
    rate = compiled.manifest.control.rate_hz
    assert len(compiled.segments) == len(synth_plan.segments)
    for segment, plan_segment in zip(compiled.segments, synth_plan.segments, strict=False):
        arrays = compiled.arrays[segment.data]
        t = arrays["t"]
        assert t[-1] == pytest.approx(plan_segment.duration_s)
        assert np.diff(t).max() <= 1 / rate + 1e-12
        np.testing.assert_allclose(arrays["q"][-1], plan_segment.q[-1], atol=1e-12)


def test_missing_npz_refused(bundle_dir):
    (bundle_dir / "segments" / "002.npz").unlink()
    with pytest.raises(ArtifactError, match=r"segments/002.npz is missing"):
        load_bundle(bundle_dir)


def test_truncated_npz_refused(bundle_dir):
    path = bundle_dir / "segments" / "001.npz"
    path.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(ArtifactError, match=r"segments/001.npz is truncated"):
        load_bundle(bundle_dir)


def test_altered_npz_refused(bundle_dir):
    path = bundle_dir / "segments" / "001.npz"
    data = bytearray(path.read_bytes())
    data[200] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(ArtifactError, match=r"001.npz does not match its sha256"):
        load_bundle(bundle_dir)


def test_garbage_npz_with_matching_hash_refused(bundle_dir):
    manifest = json.loads((bundle_dir / "manifest.json").read_text())
    path = bundle_dir / "segments" / "000.npz"
    garbage = b"not a zip file" * 10
    path.write_bytes(garbage)
    import hashlib

    manifest["files"]["segments/000.npz"].update(bytes=len(garbage), sha256=hashlib.sha256(garbage).hexdigest())
    (bundle_dir / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ArtifactError, match=r"000.npz is not a readable .npz"):
        load_bundle(bundle_dir)


def test_wrong_version_refused(bundle_dir):
    manifest = json.loads((bundle_dir / "manifest.json").read_text())
    manifest["version"] = 2
    (bundle_dir / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ArtifactError, match=r"bundle manifest version 2 is not supported"):
        load_bundle(bundle_dir)


def test_foreign_json_refused(bundle_dir, tmp_path):
    (bundle_dir / "manifest.json").write_text(json.dumps({"format": "taskc-plan", "version": 1}))
    with pytest.raises(ArtifactError, match=r"not a taskc bundle manifest \(format 'taskc-plan'"):
        load_bundle(bundle_dir)
    (bundle_dir / "manifest.json").write_text('{"format": "taskc-bun')
    with pytest.raises(ArtifactError, match=r"manifest.json: not JSON, truncated or corrupted"):
        load_bundle(bundle_dir)
    other = tmp_path / "empty"
    other.mkdir()
    with pytest.raises(ArtifactError, match=r"manifest.json is missing"):
        load_bundle(other)
    with pytest.raises(ArtifactError, match=r"not found"):
        load_bundle(tmp_path / "nowhere")


def test_write_refuses_to_replace_a_foreign_directory(compiled, tmp_path):
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep me")
    with pytest.raises(ArtifactError, match="not a bundle"):
        write_bundle(compiled, foreign)
    assert (foreign / "notes.txt").read_text() == "keep me"


def test_every_stack_instantiates_in_placo(bundle_dir):
    bundle = load_bundle(bundle_dir)
    robot = build_placo_robot(bundle.manifest, "panda")
    for index, segment in enumerate(bundle.segments):
        stack = SegmentStack(robot, segment, bundle.segment_data(index), bundle.manifest)
        types = [t.type for t in stack.tasks]
        assert types[:3] == ["fixed_base", "joint_limits", "velocity_limits"] and types[-1] == "posture"
        assert ("relative_pose" in types) == (segment.kind in ("grasp", "release", "lift", "put"))


def test_inspect_json_keys(bundle_dir):
    result = CliRunner().invoke(app, ["inspect", str(bundle_dir), "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output)
    assert [s["kind"] for s in summary["segments"]] == ["other", "grasp", "lift", "loop", "put", "release"]
    for segment in summary["segments"]:
        assert {"transition", "kind", "duration_s", "visual_servoing", "tasks"} <= set(segment)
        assert set(segment["visual_servoing"]) == {"used", "reason"}
        for task in segment["tasks"]:
            assert {"type", "level", "weight"} <= set(task)
    text = CliRunner().invoke(app, ["inspect", str(bundle_dir)])
    assert text.exit_code == 0 and "relative_pose" in text.output and "posture" in text.output


def test_inspect_refuses_a_corrupted_bundle(bundle_dir):
    (bundle_dir / "segments" / "003.npz").unlink()
    result = CliRunner().invoke(app, ["inspect", str(bundle_dir), "--json"])
    assert result.exit_code != 0
    assert "003.npz is missing" in json.loads(result.output)["message"]


def test_cli_compile(synth_plan, pick_place_world, tmp_path):
    from taskc.graph import build_graph

    plan_path = tmp_path / "plan.json"
    spec = spec_reference(ROOT / "specs" / "panda_pick_place.yaml", plan_path)
    # `taskc compile` builds the spec's graph and refuses a plan made on another one.
    graph_hash = build_graph(pick_place_world).hash
    write_plan(plan_path, synth_plan.model_copy(update={"spec": spec, "graph_hash": graph_hash}))
    result = CliRunner().invoke(app, ["compile", str(plan_path), "-o", str(tmp_path / "out"), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["segments"] == 6 and report["compile_time_s"] > 0.0
    assert bundle_summary(load_bundle(tmp_path / "out"))["segments"][1]["kind"] == "grasp"
    bad = CliRunner().invoke(app, ["compile", str(tmp_path / "none.json"), "-o", str(tmp_path / "x")])
    assert bad.exit_code != 0 and "none.json: no such plan file" in bad.output
    shutil.rmtree(tmp_path / "out")
