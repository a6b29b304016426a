"""A slip in the grasp is corrected by the lift's and the put's visual servoing (pick-and-place).

The cube's tag sits 5-7 cm from the wrist camera once the gripper has closed; a 1.2 cm slip
towards the lens brought a corner inside the camera's former 5 cm near plane, the tag went
unseen for the whole lift and put, and the cube was put 10 mm off. With a 2 cm near plane (this
test's variant of the example) the slip is measured and corrected. The example keeps its 5 cm
plane: at 2 cm the rendered camera sees the inside of the hand's hull instead of the tag
(tests/test_run_vision.py). Real planner, PlaCo and PyBullet; oracle vision.
"""

from __future__ import annotations

import numpy as np
import pytest

from taskc.run.runner import RunOptions, run_bundle

# campaign trial 4's cube pose error and slip (seed 4): 1.8 cm / 6 degrees off on the table, then
# 1.16 cm along the pads and 6.9 degrees about their normal in the gripper (7.6 mm off at the end
# with the former 5 cm near plane)
SLIP = """version: 1
faults:
  - {type: object_pose_error, object: cube, offset_m: [0.0024, 0.0175, 0.0], rotation_deg: [0.0, 0.0, 6.16]}
  - {type: slip, object: cube, offset_m: [0.0116, 0.0, 0.0], rotation_deg: [0.0, -6.9, 0.0], after: first_grasp}
"""


@pytest.fixture(scope="module")
def seed4_bundle(tmp_path_factory, pick_place_spec):
    from taskc.control import compile_bundle, write_bundle
    from taskc.graph import build_graph
    from taskc.plan.planner import plan_spec
    from taskc.world import build_world

    directory = tmp_path_factory.mktemp("slip")
    text = pick_place_spec.read_text()
    intrinsics = "      intrinsics: {width: 640, height: 480, fx: 300, fy: 300, cx: 320.5, cy: 239.5}\n"
    assert text.count(intrinsics) == 1
    spec = directory / "panda_pick_place_near2cm.yaml"
    spec.write_text(text.replace(intrinsics, intrinsics + "      near: 0.02\n"))
    outcome = plan_spec(spec, directory / "plan.json", seed=4)
    assert outcome.success
    world = build_world(spec)
    return write_bundle(compile_bundle(outcome.plan, build_graph(world), world=world), directory / "bundle")


def test_a_slipped_cube_is_seen_and_put_within_tolerance(seed4_bundle, tmp_path):
    faults = tmp_path / "slip.yaml"
    faults.write_text(SLIP)
    result = run_bundle(seed4_bundle, RunOptions(vision="oracle", faults_file=faults))
    report = result.report
    assert report.success, report.failure
    cube = next(o for o in report.objects if o.name == "cube")
    assert cube.position_error_m < 3e-3 and cube.angle_error_rad < np.radians(2)
    lift = next(s for s in report.segments if s.kind == "lift")
    assert lift.visual_servoing and lift.task_error.position_m < 3e-3  # the slip was measured and servoed
