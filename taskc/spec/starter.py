"""Starting specs for ``taskc init``: one robot, one cube on a table, moved from A to B.

A :class:`Starter` holds what differs between robots (URDF, gripper frame, finger
joints, a ready configuration with the gripper pointing down above the table, where
the table and the cube go); :func:`starter_text` writes the spec around it. The scene
is the same for every robot, in the robot's base frame (world = base, z up):

* a table: a box whose top face, ``table_top``, is the plane z = 0 (normal +z);
* a cube of edge ``cube``: its ``bottom`` face (normal -z) rests on the table, at
  A = (x, -dy, cube/2) initially and B = (x, +dy, cube/2) at the goal;
* two top handles, ``top_x`` and ``top_y`` (the second turned pi/2 about z): handle z
  points down into the cube, ``approach_axis`` [0, 0, 1], so a gripper whose frame has
  z out of the hand grasps from above. Their origin is at height ``handle_height``
  above the cube centre: 0 for fingers closing around the centre, above the top face
  for a bare flange (which must not enter the cube);
* the goal also brings the robot back to its ready configuration.

:data:`BUILT_IN` has the robots whose numbers were checked (the ready configurations
put the gripper frame 0.3-0.5 m above the table, pointing down; every one validates
and plans, see tests/test_init.py). A robot given by its URDF gets its numbers from
:func:`taskc.world.reach.starter_for_urdf`.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from taskc.errors import TaskcError
from taskc.spec.schema import spec_schema_path


class StarterError(TaskcError):
    """A starting spec cannot be written for the robot asked for."""


@dataclass(frozen=True)
class FingerJoint:
    """A finger joint of the gripper and its open and closed values (rad or m)."""

    joint: str
    open: float
    closed: float


@dataclass(frozen=True)
class Starter:
    """What a starting spec needs to know of its robot (lengths in m, angles in rad)."""

    robot: str
    about: str  # one comment line: where the model comes from
    urdf: str  # a file reference as a spec writes it
    gripper_link: str
    gripper_position: tuple[float, float, float]  # gripper frame origin in the link frame
    gripper_about: str  # comment on the gripper frame
    bodies: tuple[str, ...]
    ready: dict[str, float]
    srdf: str | None = None
    gripper_orientation: tuple[float, float, float, float] | None = None  # [x, y, z, w]
    fingers: tuple[FingerJoint, ...] = ()
    cube: float = 0.05
    handle_height: float = 0.0
    table_x: tuple[float, float] = (0.2, 0.8)  # the table top's extent along x (y: -0.6 to 0.6)
    object_x: float = 0.45
    object_dy: float = 0.15
    edit: tuple[str, ...] = field(default=())  # comment lines: what the user should check or edit


_PANDA_READY = {"panda_joint1": 0.0, "panda_joint2": -0.7853981633974483, "panda_joint3": 0.0,
                "panda_joint4": -2.356194490192345, "panda_joint5": 0.0,
                "panda_joint6": 1.5707963267948966, "panda_joint7": 0.7853981633974483}

BUILT_IN: dict[str, Starter] = {
    "panda": Starter(
        robot="panda",
        about="Franka Emika Panda shipped with PyBullet (nothing to download)",
        urdf="pybullet_data:franka_panda/panda.urdf",
        gripper_link="panda_hand",
        gripper_position=(0.0, 0.0, 0.105),
        gripper_about="between the finger pads; z points out of the hand, fingers close along y",
        bodies=("panda_hand", "panda_leftfinger", "panda_rightfinger"),
        fingers=(FingerJoint("panda_finger_joint1", 0.04, 0.0),
                 FingerJoint("panda_finger_joint2", 0.04, 0.0)),
        ready=_PANDA_READY,
    ),
    "kuka": Starter(
        robot="kuka",
        about="KUKA LBR iiwa 14 shipped with PyBullet (no gripper: a tool frame at the flange)",
        urdf="pybullet_data:kuka_iiwa/model.urdf",
        gripper_link="lbr_iiwa_link_7",
        gripper_position=(0.0, 0.0, 0.045),
        gripper_about="the flange face, z out of it: add your tool's length to z, its links "
                      "to bodies",
        bodies=("lbr_iiwa_link_7",),
        # Flange at (0.5, 0, 0.35), pointing down, arm in its vertical plane.
        ready={"lbr_iiwa_joint_1": 0.0, "lbr_iiwa_joint_2": 0.4784, "lbr_iiwa_joint_3": 0.0,
               "lbr_iiwa_joint_4": -1.7896, "lbr_iiwa_joint_5": 0.0, "lbr_iiwa_joint_6": 0.8735,
               "lbr_iiwa_joint_7": 0.0},
        # A bare flange cannot close around the cube: it "grasps" 5 mm above the top face.
        handle_height=0.03,
        table_x=(0.25, 0.85),
        object_x=0.5,
        object_dy=0.2,
    ),
    "ur5": Starter(
        robot="ur5",
        about="Universal Robots UR5 from example-robot-data (pip install 'taskc[robots]'), "
              "with its two-finger box gripper on tool0",
        urdf="example-robot-data:ur_description/urdf/ur5_gripper.urdf",
        srdf="example-robot-data:ur_description/srdf/ur5_gripper.srdf",
        gripper_link="tool0",
        gripper_position=(0.0, 0.0, 0.04),
        gripper_about="between the fixed fingers (6 cm apart along x); z points out of tool0",
        bodies=("tool0", "wrist_3_link", "ee_link"),
        # Gripper frame at (0.4, 0, 0.3), pointing down.
        ready={"shoulder_pan_joint": -0.2764, "shoulder_lift_joint": -1.7953, "elbow_joint": 1.9908,
               "wrist_1_joint": -1.7663, "wrist_2_joint": -1.5708, "wrist_3_joint": 0.0},
        cube=0.04,
        object_x=0.4,
        object_dy=0.15,
    ),
}

#: sqrt(1/2), as repr writes it: [s, s, 0, 0] is pi about the x = y diagonal (top_y's rotation).
_HALF_TURN_XY = repr(math.sqrt(0.5))


def longest_chain(urdf: Path) -> list[str]:
    """Links from a root of ``urdf`` to the end of its longest chain of joints (fixed ones count).

    On a tie the chain met first in the file wins. For an arm this ends at its tool link
    (or a finger): where ``taskc init`` puts the gripper of a robot it does not know.
    """
    try:
        robot = ET.parse(urdf).getroot()
    except (ET.ParseError, OSError) as error:
        raise StarterError(f"{urdf}: cannot read it as a URDF ({error})") from None
    children: dict[str, list[str]] = {}
    has_parent: set[str] = set()
    for joint in robot.findall("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            continue
        children.setdefault(parent.get("link", ""), []).append(child.get("link", ""))
        has_parent.add(child.get("link", ""))
    roots = [link.get("name", "") for link in robot.findall("link")
             if link.get("name", "") not in has_parent]
    if not roots:
        raise StarterError(f"{urdf}: no <link> without a parent joint (not a URDF tree?)")

    def deepest(link: str, seen: frozenset[str]) -> list[str]:
        best: list[str] = []
        for child in children.get(link, []):
            if child not in seen:
                chain = deepest(child, seen | {child})
                best = chain if len(chain) > len(best) else best
        return [link, *best]

    chains = [deepest(root, frozenset({root})) for root in roots]
    return max(chains, key=len)


def spec_name(stem: str) -> str:
    """A valid spec ``name`` from a file stem: other characters become ``_``."""
    name = re.sub(r"[^A-Za-z0-9_\-]", "_", stem)[:64]
    return name if re.match(r"[A-Za-z_]", name) else f"_{name}"[:64]


def _num(value: float) -> str:
    """A float as YAML, short: 0.45, -0.0125, 0.7071067811865476, 0.0."""
    text = repr(round(float(value), 12))
    return "0.0" if text == "-0.0" else text


def _vec(values) -> str:
    return "[" + ", ".join(_num(v) for v in values) + "]"


def _pose(position, orientation) -> str:
    if orientation is None:
        return f"{{position: {_vec(position)}}}"
    return f"{{position: {_vec(position)}, orientation: {_vec(orientation)}}}"


def _joints(values: dict[str, float], indent: int) -> str:
    pad = " " * indent
    return "\n".join(f"{pad}{joint}: {_num(value)}" for joint, value in values.items())


def _robot_section(s: Starter) -> str:
    lines = [f"  - name: {s.robot}", f"    # {s.about}", f"    urdf: {s.urdf}"]
    if s.srdf:
        lines.append(f"    srdf: {s.srdf}")
    lines.append("    base_pose: {position: [0, 0, 0]}")
    if s.fingers:
        locked = ", ".join(f"{f.joint}: {_num(f.open)}" for f in s.fingers)
        lines.append(f"    locked_joints: {{{locked}}}  # fingers held open while planning")
    lines += [
        "    grippers:",
        "      - name: gripper",
        f"        link: {s.gripper_link}",
        f"        # {s.gripper_about}",
        f"        pose: {_pose(s.gripper_position, s.gripper_orientation)}",
        "        clearance: 0.05  # the gripper's part of the pregrasp distance",
        f"        bodies: [{', '.join(s.bodies)}]",
    ]
    if s.fingers:
        lines.append("        joints:")
        lines += [f"          - {{joint: {f.joint}, open: {_num(f.open)}, "
                  f"closed: {_num(f.closed)}}}" for f in s.fingers]
    return "\n".join(lines)


def _object_section(s: Starter) -> str:
    h = s.cube / 2
    bottom = [[-h, -h, -h], [-h, h, -h], [h, h, -h], [h, -h, -h]]
    top = _vec((0, 0, s.handle_height))
    return "\n".join([
        "  - name: cube",
        f"    shape: {{type: box, size: {_vec((s.cube,) * 3)}}}",
        "    mass: 0.1",
        "    handles:",
        "      # Grasps from above: handle z points down into the cube (the approach direction);",
        "      # top_y is top_x a quarter turn about the vertical, for fingers closing either way.",
        "      - name: top_x",
        f"        pose: {{position: {top}, orientation: [1, 0, 0, 0]}}",
        "        clearance: 0.025",
        "        approach_axis: [0, 0, 1]",
        "      - name: top_y",
        f"        pose: {{position: {top}, orientation: [{_HALF_TURN_XY}, {_HALF_TURN_XY}, 0, 0]}}",
        "        clearance: 0.025",
        "        approach_axis: [0, 0, 1]",
        "    contact_surfaces:",
        "      - name: bottom  # normal -z, out of the cube: vertices clockwise seen from above",
        f"        polygon: [{', '.join(_vec(v) for v in bottom)}]",
    ])


def _environment_section(s: Starter) -> str:
    x0, x1 = s.table_x
    corners = [[x0, -0.6, 0], [x1, -0.6, 0], [x1, 0.6, 0], [x0, 0.6, 0]]
    return "\n".join([
        "environment:",
        "  obstacles:",
        "    - name: table",
        f"      shape: {{type: box, size: [{_num(x1 - x0)}, 1.2, 0.05]}}",
        f"      pose: {{position: [{_num((x0 + x1) / 2)}, 0, -0.025]}}",
        "  contact_surfaces:",
        "    - name: table_top  # normal +z: vertices counter-clockwise seen from above",
        f"      polygon: [{', '.join(_vec(v) for v in corners)}]",
    ])


def _task_section(s: Starter) -> str:
    z = s.cube / 2
    a, b = (s.object_x, -s.object_dy, z), (s.object_x, s.object_dy, z)
    ready = [f"      {s.robot}:", _joints(s.ready, 8)] if s.ready else [f"      {s.robot}: {{}}"]
    return "\n".join([
        "task:",
        "  initial:",
        "    robots:  # the ready configuration: gripper above the table, pointing down",
        *ready,
        "    objects:",
        f"      cube: {{pose: {{position: {_vec(a)}}}}}  # A, resting on the table",
        "  goal:",
        "    objects:",
        f"      cube: {{pose: {{position: {_vec(b)}}}}}  # B",
        "    robots:  # back to the ready configuration once the cube is placed",
        *ready,
    ])


def starter_text(starter: Starter, name: str) -> str:
    """The YAML text of a starting spec called ``name`` for ``starter``'s robot.

    Its first line points editors at the installed schema by absolute path, so it
    resolves wherever the spec is.
    """
    x, dy = _num(starter.object_x), _num(starter.object_dy)
    what = (f"{starter.robot} moves a {starter.cube * 100:g} cm cube on a table "
            f"from A = ({x}, -{dy}) to B = ({x}, {dy}).")
    header = [
        f"# yaml-language-server: $schema={spec_schema_path()}",
        "#",
        f"# Written by `taskc init`: {what}",
        "# World frame = the robot's base, z up; SI units, quaternions [x, y, z, w].",
        "# Every key: docs/spec-reference.md. Check with `taskc validate`, then `taskc plan`.",
        *(f"# {line}" for line in starter.edit),
    ]
    body = [
        "version: 1",
        f"name: {name}",
        f"description: {starter.robot} picks a cube at A on the table and places it at B.",
        "",
        "robots:",
        _robot_section(starter),
        "",
        "objects:",
        _object_section(starter),
        "",
        _environment_section(starter),
        "",
        _task_section(starter),
        "",
        "planner:",
        "  seed: 0",
        "  timeout_s: 60",
    ]
    return "\n".join(header + body) + "\n"
