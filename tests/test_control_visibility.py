"""Visibility (paper IV-B h): the visual-servoing decision flips with the frustum and with occlusion.

Cases are built on real worlds: the example spec's wrist camera, tilted towards the
fingers (the cube's tags are visible: visual servoing), the same camera tilted away from
them (it looks past the cube at pregrasp: out of frustum), and the tilted camera with a
small plate hung in the line of sight, 4 cm from the lens (occluded).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from control_synth import for_world, synthetic_plan

from taskc.control.compiler import compile_bundle
from taskc.control.visibility import VisibilityChecker, cameras, tags
from taskc.world import build_world

ROOT = Path(__file__).resolve().parent.parent
AWAY = "pose: {position: [0.1, 0, 0], rpy: [-0.6, 0, -1.5707963267948966]}"
TILTED = "pose: {position: [0.1, 0, 0], rpy: [0.6, 0, -1.5707963267948966]}"


def _without_table_tags(text: str) -> str:
    """The example without the tags on its table (these cases test the cube's tags alone)."""
    start = text.index("      tags:\n", text.index("    - name: table"))
    return text[:start] + text[text.index("  contact_surfaces:", start):]


def _variant(tmp_path_factory, name: str, camera: str, blocker: bool = False) -> Path:
    text = _without_table_tags((ROOT / "specs" / "panda_pick_place.yaml").read_text())
    assert TILTED in text  # the example's camera
    text = text.replace(TILTED, camera)
    if blocker:
        # A 4 cm plate in the line of sight from the camera to the cube at pregrasp.
        text = text.replace("  contact_surfaces:\n    - name: table_top",
                            "    - name: blocker\n      shape: {type: box, size: [0.04, 0.04, 0.002]}\n"
                            "      pose: {position: [0.5306, -0.15, 0.17]}\n"
                            "  contact_surfaces:\n    - name: table_top", 1)
    path = tmp_path_factory.mktemp(name) / "spec.yaml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def cases(tmp_path_factory):
    worlds = {
        "away": build_world(_variant(tmp_path_factory, "away", AWAY)),
        "tilted": build_world(_variant(tmp_path_factory, "tilted", TILTED)),
        "occluded": build_world(_variant(tmp_path_factory, "occluded", TILTED, blocker=True)),
    }
    plan = synthetic_plan(worlds["tilted"])  # one trajectory, three cameras/scenes
    return worlds, plan


def _grasp(bundle):
    return next(s for s in bundle.segments if s.kind == "grasp")


def _compile(plan, world):
    """The one trajectory compiled on ``world`` (a variant of the spec it was made on)."""
    return compile_bundle(for_world(plan, world), world=world)


def test_out_of_frustum_falls_back(cases):
    worlds, plan = cases
    grasp = _grasp(_compile(plan, worlds["away"]))
    assert grasp.visual_servoing.used is False
    assert "out of the frustum of panda/wrist_camera" in grasp.visual_servoing.reason
    task = next(t for t in grasp.tasks if t.type == "relative_pose")
    assert task.measurement == "kinematics" and "cube pose (state estimate)" in task.measured_inputs


def test_visible_tag_gives_visual_servoing(cases):
    worlds, plan = cases
    bundle = _compile(plan, worlds["tilted"])
    grasp = _grasp(bundle)
    assert grasp.visual_servoing.used is True, grasp.visual_servoing.reason
    task = next(t for t in grasp.tasks if t.type == "relative_pose")
    assert task.measurement == "vision"
    assert "cube/tag0 pose in panda/wrist_camera (vision)" in task.measured_inputs
    assert task.visual_servoing.visibility.visible_fraction == 1.0
    release = next(s for s in bundle.segments if s.kind == "release")
    assert release.visual_servoing.used is True
    # Lift and put need a feature on the support too: the table has none.
    lift = next(s for s in bundle.segments if s.kind == "lift")
    assert lift.visual_servoing.used is False
    assert "no visual feature (tag) on the environment" in lift.visual_servoing.reason


def test_occluder_flips_the_decision(cases):
    worlds, plan = cases
    grasp = _grasp(_compile(plan, worlds["occluded"]))
    assert grasp.visual_servoing.used is False
    assert "occluded from panda/wrist_camera by env/blocker" in grasp.visual_servoing.reason


def test_disabled_visual_servoing(cases):
    worlds, plan = cases
    world = worlds["tilted"]
    world.spec.controller.visual_servoing = False
    try:
        grasp = _grasp(_compile(plan, world))
    finally:
        world.spec.controller.visual_servoing = True
    assert grasp.visual_servoing.used is False and "disabled" in grasp.visual_servoing.reason


def test_single_view_reasons(cases):
    worlds, plan = cases
    world = worlds["tilted"]
    checker = VisibilityChecker(world)
    camera, tag = cameras(world)["panda"], tags(world)["cube"][0]
    grasp = next(s for s in plan.segments if s.kind == "grasp")
    q = grasp.q[0].copy()
    assert checker.view(q, camera, tag).visible
    # Turn the cube upside down: the tag faces the table, away from the camera.
    flipped = q.copy()
    flipped[world.objects["cube"].q_slice.start + 3:world.objects["cube"].q_slice.stop] = [1, 0, 0, 0]
    assert "faces away" in checker.view(flipped, camera, tag).reason
    # A cube moved 2.5 m away is no longer seen.
    far = q.copy()
    far[world.objects["cube"].q_slice.start + 2] -= 2.5
    view = checker.view(far, camera, tag)
    assert not view.visible and ("too small" in view.reason or "frustum" in view.reason)
