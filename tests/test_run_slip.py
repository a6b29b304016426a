"""A slip in the grasp is corrected by the lift's and the put's visual servoing (pick-and-place).

The slip moves the cube along the pads towards the wrist camera. The camera once sat beside the
hand and saw the cube's top tag through the hand (its 5 cm near plane clipped the hand away);
a 1.2 cm slip brought a corner of that tag inside the near plane and it went unseen for the
whole lift and put (the cube put 10 mm off). The example's camera now hangs 7 cm clear of the
hand and sees the held cube's side. Real planner, PlaCo and PyBullet; oracle and rendered vision (pupil-apriltags).
"""

from __future__ import annotations

import numpy as np
import pytest

from taskc.run.runner import RunOptions, run_bundle

# campaign trial 4's cube pose error (seed 4): 1.8 cm / 6 degrees off on the table; then the
# range's largest slip, 1.5 cm along the pads towards the lens (trial 4 drew 1.16 cm, 7.6 mm off
# at the end with the former camera) and 6.9 degrees about their normal
SLIP = """version: 1
faults:
  - {type: object_pose_error, object: cube, offset_m: [0.0024, 0.0175, 0.0], rotation_deg: [0.0, 0.0, 6.16]}
  - {type: slip, object: cube, offset_m: [0.015, 0.0, 0.0], rotation_deg: [0.0, -6.9, 0.0], after: first_grasp}
"""


@pytest.fixture(scope="module")
def seed4_bundle(tmp_path_factory, pick_place_spec):
    from taskc.control import compile_bundle, write_bundle
    from taskc.graph import build_graph
    from taskc.plan.planner import plan_spec
    from taskc.world import build_world

    directory = tmp_path_factory.mktemp("slip")
    spec = pick_place_spec
    outcome = plan_spec(spec, directory / "plan.json", seed=4)
    assert outcome.success
    world = build_world(spec)
    return write_bundle(compile_bundle(outcome.plan, build_graph(world), world=world), directory / "bundle")


# (vision, slip along the pads towards the lens): the oracle with the range's largest slip, rendered
# vision (a real detector, every rendered frame) with trial 4's own draw
@pytest.mark.parametrize("vision, slip_m", [("oracle", 0.015), ("render", 0.0116)])
def test_a_slipped_cube_is_seen_and_put_within_tolerance(seed4_bundle, tmp_path, vision, slip_m):
    faults = tmp_path / "slip.yaml"
    faults.write_text(SLIP.replace("offset_m: [0.015, 0.0, 0.0]", f"offset_m: [{slip_m}, 0.0, 0.0]"))
    result = run_bundle(seed4_bundle, RunOptions(vision=vision, faults_file=faults))
    report = result.report
    assert report.success, report.failure
    cube = next(o for o in report.objects if o.name == "cube")
    assert cube.position_error_m < 3e-3 and cube.angle_error_rad < np.radians(2)
    lift = next(s for s in report.segments if s.kind == "lift")
    assert lift.visual_servoing and lift.task_error.position_m < 3e-3  # the slip was measured and servoed
