"""The runtime end to end on real PyBullet, real PlaCo and the real planner: nominal runs, model errors,
vision dropout, failure detection and bad input.

The oracle vision (true tag poses through the same noise, latency and dropout model, no
rendering) keeps these runs short; rendered vision is exercised in test_run_vision.py and
in the slow test at the end.
"""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest

from taskc.errors import ArtifactError, SpecError
from taskc.run.report import FailureCause, dumps, read_report
from taskc.run.runner import RunError, RunOptions, run_bundle
from taskc.run.sim import Simulation

POSE_ERROR = """version: 1
faults:
  - {type: object_pose_error, object: cube, offset_m: [0.015, 0.0, 0.0], rotation_deg: [0.0, 0.0, 10.0]}
"""


@pytest.fixture(scope="module")
def pick_place_bundle(tmp_path_factory, real_plans):
    from taskc.control import compile_bundle, write_bundle

    world, graph, plan = real_plans["panda_pick_place"]
    directory = tmp_path_factory.mktemp("run") / "bundle"
    return write_bundle(compile_bundle(plan, graph, world=world), directory)


@pytest.fixture
def checked_commands(monkeypatch):
    """Every command sent to the simulated motors: finite, within position and velocity limits."""
    sent = []
    original = Simulation.apply

    def apply(self, command):
        _check_command(self, command)
        sent.append(command)
        return original(self, command)

    monkeypatch.setattr(Simulation, "apply", apply)
    return sent


def _faults(tmp_path, text: str):
    path = tmp_path / "faults.yaml"
    path.write_text(text)
    return path


BROWSER = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def nominal_run(pick_place_bundle, tmp_path_factory):
    """A nominal run (oracle vision), every command checked against the limits."""
    sent = []
    original = Simulation.apply
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(Simulation, "apply", lambda self, command: (_check_command(self, command), sent.append(1),
                                                                   original(self, command))[-1])
        result = run_bundle(pick_place_bundle, RunOptions(vision="oracle"), tmp_path_factory.mktemp("run") / "run")
    return result, sent


def _check_command(sim, command) -> None:
    world = sim.world
    for name, position, velocity in zip(sim.commanded_joints, command.positions, command.velocities, strict=False):
        joint = world.model.getJointId(name)
        q_index, v_index = world.model.idx_qs[joint], world.model.idx_vs[joint]
        assert np.isfinite(position) and np.isfinite(velocity), name
        assert world.model.lowerPositionLimit[q_index] <= position <= world.model.upperPositionLimit[q_index], name
        assert abs(velocity) <= world.model.velocityLimit[v_index] * (1 + 1e-12), name


def test_nominal_run_succeeds_and_reports(nominal_run):
    result, checked_commands = nominal_run
    report = result.report
    assert report.success, report.failure
    assert [s.ok for s in report.segments] == [True] * 7
    cube = next(o for o in report.objects if o.name == "cube")
    assert cube.position_error_m < 5e-3 and cube.angle_error_rad < np.radians(3)
    assert report.settings.vision == "oracle" and report.settings.grasp == "friction"
    assert checked_commands and report.timing.ticks > 1000
    assert {"report.json", "report.md", "vs_errors.png", "tracking.png", "run.html"} <= set(result.files)
    assert dumps(read_report(result.directory)) == dumps(report)  # the file holds the report (rounded)
    text = (result.directory / "report.md").read_text()
    assert "oracle" in text and "friction" in text
    # The estimate ends in the spec's final state: cube placed, nothing grasped.
    assert report.segments[-1].state_reached == "free"


@pytest.mark.skipif(BROWSER is None, reason="no headless browser: `apt-get install chromium` (Debian) to run it")
def test_run_html_shows_the_scene_in_a_real_browser(nominal_run, tmp_path):
    result, _ = nominal_run
    screenshot = tmp_path / "shot.png"
    subprocess.run([BROWSER, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                    "--disable-component-update", "--disable-sync", "--no-first-run",
                    f"--user-data-dir={tmp_path / 'profile'}", "--window-size=800,600",
                    "--virtual-time-budget=8000", f"--screenshot={screenshot}",
                    result.files["run.html"].resolve().as_uri()],
                   check=True, capture_output=True, timeout=180)
    from matplotlib.image import imread

    image = imread(screenshot)[:, :, :3]
    background = np.median(image.reshape(-1, 3), axis=0)
    differs = np.abs(image - background).max(axis=2) > 0.1
    assert differs.mean() > 0.02, f"only {differs.mean():.1%} of the pixels differ from the background"


def test_visual_servoing_corrects_an_object_pose_error(pick_place_bundle, tmp_path, checked_commands):
    faults = _faults(tmp_path, POSE_ERROR)
    closed = run_bundle(pick_place_bundle, RunOptions(vision="oracle", faults_file=faults), tmp_path / "vs").report
    open_loop = run_bundle(pick_place_bundle, RunOptions(vision="oracle", no_vs=True, faults_file=faults),
                           tmp_path / "novs").report
    assert closed.success, closed.failure
    cube = next(o for o in closed.objects if o.name == "cube")
    assert cube.position_error_m < 5e-3 and cube.angle_error_rad < np.radians(3)
    assert any(s.visual_servoing for s in closed.segments)
    assert not any(s.visual_servoing for s in open_loop.segments) and open_loop.settings.no_vs
    blind = next(o for o in open_loop.objects if o.name == "cube")
    # Without vision the grasp is made where the spec says the cube is: the error stays.
    assert blind.angle_error_rad > 3 * cube.angle_error_rad and blind.angle_error_rad > np.radians(5)
    assert not open_loop.success and open_loop.failure.cause == FailureCause.ERROR_BEYOND_BOUND


def test_vision_dropout_during_a_servoed_segment_stops_safely_or_succeeds(pick_place_bundle, tmp_path,
                                                                           checked_commands):
    faults = _faults(tmp_path, POSE_ERROR + "  - {type: vision_dropout, probability: 0.5, segment: 1}\n")
    report = run_bundle(pick_place_bundle, RunOptions(vision="oracle", faults_file=faults), tmp_path / "d").report
    assert report.success or report.failure.cause in (FailureCause.VISION_LOST, FailureCause.ERROR_BEYOND_BOUND)
    assert checked_commands  # every command was finite and within limits (the fixture asserts it)


def test_a_drop_is_detected_with_its_cause(pick_place_bundle, tmp_path, checked_commands):
    faults = _faults(tmp_path, "version: 1\nfaults:\n  - {type: drop, object: cube, segment: 3, at_fraction: 0.5}\n")
    report = run_bundle(pick_place_bundle, RunOptions(vision="oracle", faults_file=faults), tmp_path / "drop").report
    assert not report.success
    assert report.failure.cause == FailureCause.OBJECT_DROPPED and report.failure.segment == 3
    assert "cube" in report.failure.message
    assert [s.ok for s in report.segments] == [True, True, True, False]


def test_fixed_grasp_mode_is_reported(pick_place_bundle, tmp_path):
    report = run_bundle(pick_place_bundle, RunOptions(vision="oracle", grasp_mode="fixed"), tmp_path / "f").report
    assert report.success, report.failure
    assert report.settings.grasp == "fixed"


def test_bad_inputs_give_one_clear_message(pick_place_bundle, tmp_path):
    truncated = tmp_path / "truncated"
    shutil.copytree(pick_place_bundle, truncated)
    data = truncated / "segments" / "001.npz"
    data.write_bytes(data.read_bytes()[:100])
    with pytest.raises(ArtifactError, match="001.npz is truncated"):
        run_bundle(truncated, RunOptions(vision="oracle"), tmp_path / "x")
    altered = tmp_path / "altered"
    shutil.copytree(pick_place_bundle, altered)
    manifest = json.loads((altered / "manifest.json").read_text())
    manifest["spec"]["sha256"] = "0" * 64
    (altered / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ArtifactError, match="changed since the bundle was compiled"):
        run_bundle(altered, RunOptions(vision="oracle"), tmp_path / "x")
    wrong_key = _faults(tmp_path,
                        "version: 1\nfaults:\n  - {type: object_pose_error, object: cube, offest_m: [0, 0, 0]}\n")
    with pytest.raises(SpecError, match=r"faults.yaml:3:\d+: .*offest_m.*did you mean `offset_m`"):
        run_bundle(pick_place_bundle, RunOptions(vision="oracle", faults_file=wrong_key), tmp_path / "x")
    assert not (tmp_path / "x").exists()  # nothing written half


def test_render_vision_needs_a_camera(tmp_path, pick_place_spec):
    from ruamel.yaml import YAML

    from taskc.control import compile_bundle, write_bundle
    from taskc.graph import build_graph
    from taskc.plan.planner import plan_world
    from taskc.world import build_world

    yaml = YAML()
    document = yaml.load(pick_place_spec.read_text())
    del document["robots"][0]["camera"]
    spec = tmp_path / "camera_less.yaml"  # its models come from pybullet_data: no relative path to keep
    with open(spec, "w") as stream:
        yaml.dump(document, stream)
    world = build_world(spec)
    graph = build_graph(world)
    outcome = plan_world(world, graph, spec, tmp_path / "plan.json", seed=0)
    assert outcome.success
    bundle = write_bundle(compile_bundle(outcome.plan, graph, world=world), tmp_path / "bundle")
    with pytest.raises(RunError, match="has no camera.*--vision oracle"):
        run_bundle(bundle, RunOptions(vision="render"), tmp_path / "run")


@pytest.mark.slow
def test_rendered_vision_corrects_an_object_pose_error(pick_place_bundle, tmp_path):
    faults = _faults(tmp_path, POSE_ERROR)
    report = run_bundle(pick_place_bundle, RunOptions(vision="render", faults_file=faults), tmp_path / "r").report
    assert report.success, report.failure
    cube = next(o for o in report.objects if o.name == "cube")
    assert cube.position_error_m < 5e-3 and cube.angle_error_rad < np.radians(3)
