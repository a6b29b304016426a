"""AprilTag 36h11 fiducials in the simulated scene: where the spec puts them, their textured bodies.

A tag of the spec (on an object, a gripper or an obstacle) is a frame of the world model,
``<object>/tag<id>``, ``<robot>/<gripper>/tag<id>`` or ``env/<obstacle>/tag<id>``: origin
at the tag centre, z out of the face, x towards the image's right, y towards its top (as
seen from the front).
``size`` is the edge of the black square.

In PyBullet each tag is a *decal*: a static, collision-free body whose visual is a square
OBJ with hand-made texture coordinates (OBJ ``vt`` v=0 is the image's bottom) and a
``.mtl`` whose ``map_Kd`` is the tag image, lifted :data:`DECAL_LIFT` along the tag's z so
it does not z-fight with the face it lies on. Before each rendering, :meth:`TagDecals.place`
moves every decal to its frame's true pose. (A texture on the object's own box shape would
be spread over all its faces and never detected.)

The image: OpenCV's 36h11 marker (black border of one bit, 6 x 6 data bits), turned 180°
(OpenCV's 36h11 images are the official ones rotated, which would make the detector report
an extra Rz(π)), inside a white quiet zone one bit wide: 10 x 10 bits for a black square of 8.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pinocchio as pin
import pybullet

from taskc.spec.models import Spec

#: Bits across the black square (border + 6 data bits + border) and across the whole image.
BLACK_BITS = 8
IMAGE_BITS = BLACK_BITS + 2
#: Texture pixels per bit.
PIXELS_PER_BIT = 32
#: Height (m) of a decal above its tag frame's x-y plane.
DECAL_LIFT = 2e-4

FAMILY = "tag36h11"


@dataclass(frozen=True)
class TagPlacement:
    """A tag of the spec: its id, black-square edge ``size`` (m) and world-model frame name."""

    tag_id: int
    size: float
    frame: str


def tag_placements(spec: Spec) -> list[TagPlacement]:
    """Every tag the spec places: on objects, grippers and obstacles, with its world-model frame.

    Frames: ``<object>/tag<id>``, ``<robot>/<gripper>/tag<id>``, ``env/<obstacle>/tag<id>``.
    """
    placements = [
        TagPlacement(tag.id, tag.size, f"{obj.name}/tag{tag.id}")
        for obj in spec.objects
        for tag in obj.tags
    ]
    placements += [
        TagPlacement(tag.id, tag.size, f"{robot.name}/{gripper.name}/tag{tag.id}")
        for robot in spec.robots
        for gripper in robot.grippers
        for tag in gripper.tags
    ]
    placements += [
        TagPlacement(tag.id, tag.size, f"env/{obstacle.name}/tag{tag.id}")
        for obstacle in spec.environment.obstacles
        for tag in obstacle.tags
    ]
    return placements


def tag_image(tag_id: int) -> np.ndarray:
    """The 36h11 tag ``tag_id`` as the official image (uint8, 255 white), quiet zone included.

    ``IMAGE_BITS * PIXELS_PER_BIT`` pixels square; row 0 is the top of the tag.
    """
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    marker = cv2.aruco.generateImageMarker(
        dictionary, tag_id, BLACK_BITS * PIXELS_PER_BIT, borderBits=1
    )
    marker = np.rot90(marker, 2)
    return np.pad(marker, PIXELS_PER_BIT, constant_values=255)


_OBJ = """mtllib {name}.mtl
v -0.5 -0.5 0
v 0.5 -0.5 0
v 0.5 0.5 0
v -0.5 0.5 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
usemtl tag
f 1/1/1 2/2/1 3/3/1
f 1/1/1 3/3/1 4/4/1
"""

_MTL = """newmtl tag
Ka 1 1 1
Kd 1 1 1
Ks 0 0 0
map_Kd {name}.png
"""

_URDF = """<?xml version="1.0"?>
<robot name="{name}">
  <link name="base_link">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual>
      <geometry><mesh filename="{name}.obj" scale="1 1 1"/></geometry>
    </visual>
  </link>
</robot>
"""


def write_tag_asset(directory: Path, tag_id: int) -> Path:
    """Write the unit-square decal of tag ``tag_id`` (URDF, OBJ, MTL, PNG) into ``directory``.

    The square spans [-0.5, 0.5]² in its x-y plane (the whole image, quiet zone included);
    load it with ``globalScaling`` = the image's edge in metres.
    """
    name = f"{FAMILY}_{tag_id:03d}"
    if not cv2.imwrite(str(directory / f"{name}.png"), tag_image(tag_id)):
        raise OSError(f"could not write {directory / f'{name}.png'}")
    (directory / f"{name}.obj").write_text(_OBJ.format(name=name))
    (directory / f"{name}.mtl").write_text(_MTL.format(name=name))
    urdf = directory / f"{name}.urdf"
    urdf.write_text(_URDF.format(name=name))
    return urdf


class TagDecals:
    """The decal bodies of ``placements`` in PyBullet client ``client``.

    The assets are generated into a temporary directory, loaded, and deleted (PyBullet
    keeps the texture once loaded).
    """

    def __init__(self, client: int, placements: list[TagPlacement]):
        self.client = client
        self.placements = list(placements)
        self.bodies: list[int] = []
        with tempfile.TemporaryDirectory(prefix="taskc-tags-") as directory:
            for placement in self.placements:
                urdf = write_tag_asset(Path(directory), placement.tag_id)
                edge = placement.size * IMAGE_BITS / BLACK_BITS
                self.bodies.append(
                    pybullet.loadURDF(
                        str(urdf), useFixedBase=True, globalScaling=edge, physicsClientId=client
                    )
                )

    def place(self, frame_pose) -> None:
        """Move every decal onto its tag: ``frame_pose(frame) -> T_world_tag`` (``pin.SE3``)."""
        lift = pin.SE3(np.eye(3), np.array([0.0, 0.0, DECAL_LIFT]))
        for placement, body in zip(self.placements, self.bodies, strict=False):
            xyzquat = pin.SE3ToXYZQUAT(frame_pose(placement.frame) * lift)
            pybullet.resetBasePositionAndOrientation(
                body, xyzquat[:3].tolist(), xyzquat[3:].tolist(), physicsClientId=self.client
            )
