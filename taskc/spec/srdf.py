"""Handles and contact surfaces of an object read from its SRDF, as HPP reads them.

HPP's SRDF extension (hpp-manipulation-urdf) describes, inside ``<robot>``:

* ``<handle name clearance>`` with ``<position>x y z w qx qy qz</position>`` or
  ``<position xyz="x y z" wxyz="w qx qy qz"/>`` (the handle frame in the frame of
  ``<link name>``; the quaternion is written **w first**), an optional ``<mask>`` of 6
  booleans and an optional approaching direction (element or attribute; default x);
* ``<contact name>`` with ``<link name>``, ``<point>`` (3 N coordinates in the link frame)
  and ``<shape>``: for each polygon its vertex count then its vertex indices, in order
  (the normal follows the right-hand rule of that order, out of the object).

:func:`read_object_srdf` turns them into the spec's :class:`~taskc.spec.models.Handle` and
:class:`~taskc.spec.models.ContactSurface` (quaternion reordered to ``[x, y, z, w]``). A
contact of one polygon keeps its name; one of several polygons becomes one surface per
polygon, ``<name>_0``, ``<name>_1``, ... (a placement on any of them is a placement of the
contact, as in HPP). Only elements on the object's root link are supported: the object
frame is that link's frame. Grippers in a robot's SRDF are not read (the spec names them).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from taskc.spec.models import ContactSurface, Handle, Pose
from taskc.spec.urdf_info import parse_robot_xml


class SrdfError(ValueError):
    """The SRDF cannot be read as handles and contacts; the message says where and why."""


def _floats(element: ET.Element | None, what: str, count: int | None = None) -> list[float]:
    if element is None or not (element.text or "").split():
        raise SrdfError(f"{what}: missing")
    try:
        values = [float(v) for v in element.text.split()]
    except ValueError:
        raise SrdfError(f"{what}: not a list of numbers: {element.text.strip()[:60]!r}") from None
    if count is not None and len(values) != count:
        raise SrdfError(f"{what}: {len(values)} numbers, expected {count}")
    return values


def _link(element: ET.Element, what: str, root_link: str) -> None:
    link = element.find("link")
    name = link.get("name") if link is not None else None
    if name != root_link:
        raise SrdfError(f"{what} is on link `{name}`, not on the object's root link `{root_link}`: "
                        "only root-link handles and contacts are supported")


def _handle(element: ET.Element, root_link: str) -> Handle:
    name = element.get("name", "")
    what = f"handle `{name}`"
    _link(element, what, root_link)
    x, y, z, w, qx, qy, qz = _position(element.find("position"), what)
    fields = {"name": name, "pose": Pose(position=[x, y, z], orientation=[qx, qy, qz, w])}
    if element.get("clearance") is not None:
        fields["clearance"] = float(element.get("clearance"))
    mask = element.find("mask")
    if mask is not None:
        words = (mask.text or "").split()
        if len(words) != 6 or any(word not in ("true", "false") for word in words):
            raise SrdfError(f"{what} <mask>: expected 6 of true/false, got {mask.text!r}")
        fields["mask"] = [word == "true" for word in words]
    direction = element.find("approaching_direction")
    if direction is not None:
        fields["approach_axis"] = _floats(direction, f"{what} <approaching_direction>", 3)
    elif element.get("approaching_direction") is not None:
        fields["approach_axis"] = _numbers(element.get("approaching_direction"), f"{what} approaching_direction", 3)
    return Handle(**fields)


def _numbers(text: str, what: str, count: int) -> list[float]:
    element = ET.Element("value")
    element.text = text
    return _floats(element, what, count)


def _position(element: ET.Element | None, what: str) -> list[float]:
    """``x y z w qx qy qz``: the text form, or the attributes ``xyz`` and ``wxyz`` (both HPP's)."""
    if element is not None and element.get("xyz") is not None:
        return (_numbers(element.get("xyz"), f"{what} <position xyz>", 3)
                + _numbers(element.get("wxyz", "1 0 0 0"), f"{what} <position wxyz>", 4))
    return _floats(element, f"{what} <position>", 7)


def _contacts(element: ET.Element, root_link: str) -> list[ContactSurface]:
    name = element.get("name", "")
    what = f"contact `{name}`"
    _link(element, what, root_link)
    coordinates = _floats(element.find("point"), f"{what} <point>")
    if len(coordinates) % 3:
        raise SrdfError(f"{what} <point>: {len(coordinates)} numbers, not a multiple of 3")
    points = [coordinates[i:i + 3] for i in range(0, len(coordinates), 3)]
    shape = [int(v) for v in _floats(element.find("shape"), f"{what} <shape>")]
    polygons, k = [], 0
    while k < len(shape):
        count = shape[k]
        indices = shape[k + 1:k + 1 + count]
        if count < 3 or len(indices) != count or any(not 0 <= i < len(points) for i in indices):
            raise SrdfError(f"{what} <shape>: polygon {len(polygons)} has bad vertex indices {indices}")
        polygons.append([points[i] for i in indices])
        k += 1 + count
    if len(polygons) == 1:
        return [(name, ContactSurface(name=name, polygon=polygons[0]))]
    return [(name, ContactSurface(name=f"{name}_{i}", polygon=p)) for i, p in enumerate(polygons)]


def read_object_srdf(path: Path, root_link: str) -> tuple[list[Handle], list[tuple[str, ContactSurface]]]:
    """Handles, and (SRDF contact name, surface) pairs, of the SRDF at ``path`` on the object's ``root_link``."""
    root = parse_robot_xml(path, "an SRDF", SrdfError)
    try:
        handles = [_handle(e, root_link) for e in root.findall("handle")]
        contacts = [s for e in root.findall("contact") for s in _contacts(e, root_link)]
    except (ValueError, TypeError) as error:  # pydantic's ValidationError is a ValueError
        raise SrdfError(f"{path.name}: {error}") from None
    return handles, contacts
