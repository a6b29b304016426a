"""What the cross-checks need to know of a URDF: its links, its joint tree with limits, its meshes.

Parsed with :mod:`xml.etree` (milliseconds, no Pinocchio) and cached per file
and modification time, so validating many specs on one robot parses it once.
"""

from __future__ import annotations

import functools
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

#: URDF joint types that have a configuration value.
MOVABLE_TYPES = ("revolute", "prismatic", "continuous")


@dataclass(frozen=True)
class UrdfJoint:
    """A URDF joint: its type, position limits (``-inf``/``inf`` when unbounded) and place in the tree.

    ``origin`` is the translation (m) of the child link's frame in the parent link's
    frame at joint value 0 (``<origin xyz>``).
    """

    name: str
    type: str
    lower: float
    upper: float
    parent: str = ""
    child: str = ""
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def movable(self) -> bool:
        return self.type in MOVABLE_TYPES

    def within_limits(self, value: float, tolerance: float = 1e-9) -> bool:
        return self.lower - tolerance <= value <= self.upper + tolerance


@dataclass(frozen=True)
class UrdfInfo:
    """Link and joint names of one URDF file."""

    robot_name: str
    links: frozenset[str]
    joints: dict[str, UrdfJoint]
    meshes: tuple[tuple[str, str], ...] = ()  # (link, filename as written) of every visual and collision mesh

    @property
    def movable_joints(self) -> list[str]:
        return [name for name, joint in self.joints.items() if joint.movable]


class UrdfParseError(ValueError):
    """The file is not a readable URDF; the message says why."""


def parse_robot_xml(path: Path, kind: str, error: type[ValueError]) -> ET.Element:
    """The ``<robot>`` root element of the file at ``path`` (``kind``: what it should be, "a URDF");
    an unreadable file, invalid XML or another root element raises ``error`` naming the file."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as failure:
        raise error(f"{path} is not valid XML: {failure}") from None
    except OSError as failure:
        raise error(f"cannot read {path}: {failure.strerror}") from None
    if root.tag != "robot":
        raise error(f"{path} is not {kind} (root element <{root.tag}>, expected <robot>)")
    return root


def read_urdf(path: Path) -> UrdfInfo:
    """Links and joints of the URDF at ``path`` (cached while the file is unchanged)."""
    path = Path(path).resolve()
    return _read_cached(path, path.stat().st_mtime_ns)


@functools.lru_cache(maxsize=64)
def _read_cached(path: Path, mtime_ns: int) -> UrdfInfo:
    root = parse_robot_xml(path, "a URDF", UrdfParseError)
    links = frozenset(link.get("name", "") for link in root.findall("link"))
    joints = {}
    for element in root.findall("joint"):
        joint = _joint(element)
        joints[joint.name] = joint
    meshes = tuple((link.get("name", ""), mesh.get("filename", ""))
                   for link in root.findall("link") for mesh in link.iter("mesh"))
    return UrdfInfo(robot_name=root.get("name", ""), links=links, joints=joints, meshes=meshes)


def _joint(element: ET.Element) -> UrdfJoint:
    kind = element.get("type", "fixed")
    lower, upper = -math.inf, math.inf
    limit = element.find("limit")
    if kind in ("revolute", "prismatic") and limit is not None:
        lower = _float(limit.get("lower"), 0.0)
        upper = _float(limit.get("upper"), 0.0)
    parent, child, origin = element.find("parent"), element.find("child"), element.find("origin")
    xyz = (origin.get("xyz") if origin is not None else None) or "0 0 0"
    offset = tuple(_float(c, 0.0) for c in (xyz.split() + ["0", "0", "0"])[:3])
    return UrdfJoint(name=element.get("name", ""), type=kind, lower=lower, upper=upper,
                     parent=parent.get("link", "") if parent is not None else "",
                     child=child.get("link", "") if child is not None else "", origin=offset)


def _float(text: str | None, default: float) -> float:
    try:
        return float(text) if text is not None else default
    except ValueError:
        return default
