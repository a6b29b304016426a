"""Roles of a lift/put segment when two held objects both rest on a surface (regression).

``segment_roles`` looks, among the held grasps, for the object lying on a contact surface at
the segment's placed end (start of a lift, end of a put). With two held grasps whose objects
both rest on a surface it compared a distance with a surface name and raised ``TypeError``
(fixed in 814afa8); the closest placement must win.

The world is the dual-arm example with a second box (``crate``) on the table; the two arms
are brought by inverse kinematics onto the top handles of the two boxes, which stand on the
table at chosen heights (within the contact tolerance), so the roles come from the geometry.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from control_synth import ik

from taskc.control.compiler import (
    CONTACT_TOLERANCE,
    SegmentPath,
    geometric_grasps,
    placement_of,
    segment_roles,
)
from taskc.world import build_world

ROOT = Path(__file__).resolve().parent.parent
CRATE = """  - name: crate   # a second box: two held objects can rest on the table at once
    shape: {type: box, size: [0.06, 0.06, 0.12]}
    mass: 0.2
    handles:
      - name: top_x
        pose: {position: [0, 0, 0.04], orientation: [1, 0, 0, 0]}
        clearance: 0.03
        approach_axis: [0, 0, 1]
    contact_surfaces:
      - name: bottom
        polygon: [[-0.03, -0.03, -0.06], [-0.03, 0.03, -0.06], [0.03, 0.03, -0.06], [0.03, -0.03, -0.06]]

environment:"""
BOX_INITIAL = "      box: {pose: {position: [0, -0.08, 0.06]}}"
#: Where the boxes stand (x, y of their centres, m): each within reach of the arm on its side.
BOX_XY, CRATE_XY = (0.0, -0.12), (0.0, 0.12)
HALF_HEIGHT = 0.06  # the boxes' centres are 6 cm above their bottom faces


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    text = (ROOT / "specs" / "dual_panda_box_flip.yaml").read_text()
    assert "\nenvironment:" in text and BOX_INITIAL in text
    text = text.replace("\nenvironment:", "\n" + CRATE, 1)
    text = text.replace(BOX_INITIAL, BOX_INITIAL + "\n      crate: {pose: {position: [0, 0.08, 0.06]}}", 1)
    path = tmp_path_factory.mktemp("two_boxes") / "spec.yaml"
    path.write_text(text)
    return build_world(path)


def _both_held_on_the_table(world, box_gap: float, crate_gap: float) -> np.ndarray:
    """Boxes ``*_gap`` metres above the table, ``left`` holding the box and ``right`` the crate."""
    q = world.initial_configuration()
    for name, (x, y), gap in (("box", BOX_XY, box_gap), ("crate", CRATE_XY, crate_gap)):
        world.set_object_pose(q, name, pin.SE3(np.eye(3), np.array([x, y, HALF_HEIGHT + gap])))
    q = ik(world, q, "left/gripper", world.frame_pose(q, "box/top_x"), robot="left")
    q = ik(world, q, "right/gripper", world.frame_pose(q, "crate/top_x"), robot="right")
    assert geometric_grasps(world, q) == {("left/gripper", "box/top_x"), ("right/gripper", "crate/top_x")}
    assert world.is_collision_free(q)
    return q


@pytest.mark.parametrize("kind", ["lift", "put"])
@pytest.mark.parametrize(("box_gap", "crate_gap", "closest"), [(0.0, 0.003, "box"), (0.004, 0.001, "crate")],
                         ids=["box_closer", "crate_closer"])
def test_closest_placement_wins_when_two_held_objects_rest_on_surfaces(world, kind, box_gap, crate_gap,
                                                                       closest):
    q = _both_held_on_the_table(world, box_gap, crate_gap)
    # Both rest on the table within the contact tolerance: the case that raised TypeError.
    found = {name: placement_of(world, q, name) for name in ("box", "crate")}
    assert all(f is not None and f[1] == "env/table_top" for f in found.values()), found
    assert found["box"][2] == pytest.approx(box_gap, abs=1e-9) and box_gap <= CONTACT_TOLERANCE
    assert found["crate"][2] == pytest.approx(crate_gap, abs=1e-9) and crate_gap <= CONTACT_TOLERANCE
    segment = SegmentPath(index=0, transition=f"a {kind}", kind=kind, source_state="", target_state="",
                          t_start=0.0, duration=1.0, times=np.array([0.0, 1.0]), q=np.array([q, q]))
    roles = segment_roles(world, segment)  # no graph: the grasps come from the geometry
    assert roles.source == "geometry"
    assert roles.held_start == roles.held_end == {("left/gripper", "box/top_x"), ("right/gripper", "crate/top_x")}
    gripper = {"box": "left/gripper", "crate": "right/gripper"}[closest]
    assert (roles.gripper, roles.handle, roles.object) == (gripper, f"{closest}/top_x", closest)
    assert (roles.object_surface, roles.surface) == (f"{closest}/bottom", "env/table_top")
