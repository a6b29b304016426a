"""Collision pairs of the world model and the collision checker.

Pair selection, from all geometry pairs:

1. drop pairs that can never move relative to each other (both on the same joint,
   or both static: obstacles and fixed robot bases hang off the universe joint);
2. drop pairs of one robot's links that are adjacent in its kinematic tree
   (only within a robot: obstacles also hang off the universe, and a naive
   adjacency test would drop table-vs-link1);
3. drop the pairs an SRDF disables, when the robot has one; otherwise drop the
   robot's self pairs found never (or always) in collision over random samples of
   its joint space (MoveIt setup-assistant style), cached on disk under a key of
   everything that decides the result (:func:`self_pair_cache_key`);
4. with the locked joints known (:class:`RobotMotion`), drop the pairs that stay rigid
   (every joint between the two bodies locked: a locked mobile base and the kitchen
   around it), and the pairs of a static body (an obstacle, a robot body hanging off the
   universe through locked joints) and a robot body that can never come near it: the
   body's points lie within ``R`` of its static ancestor's origin ``o`` (``R`` the chain
   of joint offsets from ``o``, the largest travel of the prismatic joints on it, the
   body's offset and bounding radius; an unlocked planar base widens ``o`` to the x-y box
   of its limits), so ``|c - o| - r - R > REACH_MARGIN`` (``c``, ``r`` the static body's
   bounding sphere) proves the pair free in every configuration. Objects move anywhere:
   their pairs are kept, and so are those of a chain through a free-flyer.

Objects rest on surfaces, so touching must not count as colliding: the collision
geometry of a primitive object is shrunk by :data:`CONTACT_TOLERANCE` on every
side (see :func:`taskc.world.build.coal_geometry`; coal refuses negative security
margins against meshes, so a margin is not an option).
"""

from __future__ import annotations

import hashlib
import json
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from taskc.world.build import AssembledModel, Ownership

#: Random samples used to find never-colliding self pairs when no SRDF is given.
SELF_PAIR_SAMPLES = 2000

#: Seed of the joint samples (the same pairs are dropped on every machine).
SELF_PAIR_SEED = 0

#: A self pair colliding in at least this fraction of the samples counts as always colliding.
ALWAYS_COLLIDING_FRACTION = 0.95

#: Bumped when the sampler's algorithm changes, so that older cache files are not read.
_CACHE_FORMAT = 2

#: Metres: how far beyond its reach bound a static body must lie for a pair to be dropped (step 4).
REACH_MARGIN = 0.05

#: Joints that only rotate their child about their origin (the distance to it is kept).
_ROTATIONS = ("JointModelR", "JointModelSpherical")
#: Joints that translate their child along an axis, as far as their limits.
_PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismatic")


@dataclass(frozen=True)
class RobotMotion:
    """How the world's robots may move, for pair selection (step 4 of the module docstring).

    ``q`` is a configuration with the locked joints at their values, ``locked`` the joint ids
    that never move (locked 1-DoF joints and locked planar bases), ``planar_boxes`` the x-y
    ``(low, high)`` limits of each unlocked planar base, by joint id.
    """

    q: np.ndarray
    locked: frozenset[int]
    planar_boxes: dict[int, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)


def cache_dir() -> Path:
    """Where computed self pairs are cached: ``$TASKC_CACHE_DIR/collision-pairs``, by default
    under ``~/.cache/taskc`` (the test suite points ``TASKC_CACHE_DIR`` to a temporary
    directory)."""
    default = os.path.join(os.path.expanduser("~"), ".cache", "taskc")
    root = os.environ.get("TASKC_CACHE_DIR") or default
    return Path(root) / "collision-pairs"


def _link_name(model: pin.Model, geometry: pin.GeometryObject) -> str:
    return model.frames[geometry.parentFrame].name


def candidate_pairs(assembled: AssembledModel) -> list[tuple[int, int]]:
    """Geometry index pairs that can move relative to each other, minus adjacent robot links."""
    model, geoms = assembled.model, assembled.collision.geometryObjects
    pairs = []
    for a in range(len(geoms)):
        for b in range(a + 1, len(geoms)):
            ja, jb = geoms[a].parentJoint, geoms[b].parentJoint
            if ja == jb:
                continue
            owner_a = assembled.ownership[geoms[a].name]
            owner_b = assembled.ownership[geoms[b].name]
            same_robot = owner_a.kind == "robot" and owner_a == owner_b
            if same_robot and (model.parents[ja] == jb or model.parents[jb] == ja):
                continue
            pairs.append((a, b))
    return pairs


def srdf_disabled_links(srdf_path: Path) -> set[frozenset[str]]:
    """Link-name pairs an SRDF's ``<disable_collisions>`` elements name."""
    root = ET.parse(srdf_path).getroot()
    return {frozenset((e.get("link1"), e.get("link2"))) for e in root.iter("disable_collisions")}


class _SelfPairSampler:
    """Finds a robot's self pairs never (or always) colliding over random joint samples."""

    def __init__(self, assembled: AssembledModel, robot: str, pairs: list[tuple[int, int]]):
        self.assembled = assembled
        self.robot = robot
        self.pairs = pairs

    def disabled(self, samples: int, seed: int, always: float) -> set[tuple[str, str]]:
        """Pairs colliding in none of ``samples`` uniform joint samples (``seed``), or in at
        least the fraction ``always`` of them."""
        model = self.assembled.model
        geometry = pin.GeometryModel()
        for obj in self.assembled.collision.geometryObjects:
            geometry.addGeometryObject(obj)
        for a, b in self.pairs:
            geometry.addCollisionPair(pin.CollisionPair(a, b))
        data, geometry_data = model.createData(), pin.GeometryData(geometry)
        rng = np.random.default_rng(seed)
        counts = np.zeros(len(self.pairs), dtype=int)
        joints = [j for j in range(1, model.njoints)
                  if model.names[j].startswith(f"{self.robot}/") and model.nqs[j] == 1]
        indices = np.array([model.idx_qs[j] for j in joints], dtype=int)
        lower, upper = model.lowerPositionLimit[indices], model.upperPositionLimit[indices]
        q = pin.neutral(model)
        for _ in range(samples):
            q[indices] = rng.uniform(lower, upper)
            pin.updateGeometryPlacements(model, data, geometry, geometry_data, q)
            pin.computeCollisions(geometry, geometry_data, False)
            counts += np.array([r.isCollision() for r in geometry_data.collisionResults], dtype=int)
        names = self.assembled.collision.geometryObjects
        return {
            (names[a].name, names[b].name)
            for (a, b), count in zip(self.pairs, counts, strict=True)
            if count == 0 or count >= always * samples
        }


def select_pairs(assembled: AssembledModel, srdf_paths: dict[str, Path | None],
                 urdf_texts: dict[str, str], motion: RobotMotion | None = None):
    """The collision pairs kept, and a report of why others were dropped.

    Returns ``(pairs, report)`` where ``report`` maps a reason to its count (step 4 only with
    ``motion``).
    """
    model, geoms = assembled.model, assembled.collision.geometryObjects
    pairs = candidate_pairs(assembled)
    report = {"candidates": len(pairs), "srdf": 0, "never_or_always_colliding": 0}
    for robot, srdf in srdf_paths.items():
        prefix = f"{robot}/"
        owner = Ownership("robot", robot)
        own = [(a, b) for a, b in pairs
               if assembled.ownership[geoms[a].name] == owner == assembled.ownership[geoms[b].name]]
        if srdf is not None:
            disabled_links = srdf_disabled_links(srdf)
            drop = {
                (a, b) for a, b in own
                if frozenset((_link_name(model, geoms[a])[len(prefix):],
                              _link_name(model, geoms[b])[len(prefix):])) in disabled_links
            }
            report["srdf"] += len(drop)
        else:
            names = _cached_self_pairs(assembled, robot, own, urdf_texts[robot])
            drop = {(a, b) for a, b in own if (geoms[a].name, geoms[b].name) in names}
            report["never_or_always_colliding"] += len(drop)
        pairs = [p for p in pairs if p not in drop]
    if motion is not None:
        pairs = _ReachFilter(assembled, motion).filter(pairs, report)
    report["kept"] = len(pairs)
    return pairs, report


class _ReachFilter:
    """Step 4 of the module docstring: rigid pairs, and static bodies beyond a robot body's reach."""

    def __init__(self, assembled: AssembledModel, motion: RobotMotion):
        self.assembled, self.motion = assembled, motion
        model = assembled.model
        self.model, self.data = model, model.createData()
        self.geometry_data = pin.GeometryData(assembled.collision)
        pin.updateGeometryPlacements(model, self.data, assembled.collision, self.geometry_data, motion.q)
        #: each joint's nearest ancestor (itself included) that moves; 0 for a static body
        self.rigid_root = {0: 0}
        for j in range(1, model.njoints):
            self.rigid_root[j] = self.rigid_root[model.parents[j]] if j in motion.locked else j

    def filter(self, pairs: list[tuple[int, int]], report: dict[str, int]) -> list[tuple[int, int]]:
        geoms = self.assembled.collision.geometryObjects
        kept, rigid, far = [], 0, 0
        for a, b in pairs:
            ra, rb = self.rigid_root[geoms[a].parentJoint], self.rigid_root[geoms[b].parentJoint]
            if ra == rb:
                rigid += 1
            elif (ra == 0 or rb == 0) and self._beyond_reach(*((a, b) if ra == 0 else (b, a))):
                far += 1
            else:
                kept.append((a, b))
        report["rigid"], report["beyond_reach"] = rigid, far
        return kept

    def _sphere(self, index: int) -> tuple[np.ndarray, float]:
        """Bounding sphere of a geometry's shape: centre in the shape's own frame, radius."""
        geometry = self.assembled.collision.geometryObjects[index]
        geometry.geometry.computeLocalAABB()
        return np.asarray(geometry.geometry.aabb_center), float(geometry.geometry.aabb_radius)

    def _beyond_reach(self, static: int, moving: int) -> bool:
        """True when robot geometry ``moving`` can never come within REACH_MARGIN of ``static``."""
        owner = self.assembled.ownership[self.assembled.collision.geometryObjects[moving].name]
        if owner.kind != "robot":
            return False
        region = self._region(moving)
        if region is None:
            return False
        low, high, reach = region
        centre, radius = self._sphere(static)
        centre = self.geometry_data.oMg[static].act(centre)
        gap = np.linalg.norm(centre - np.clip(centre, low, high))
        return gap - radius - reach > REACH_MARGIN

    def _region(self, index: int):
        """``(low, high, R)``: every point of geometry ``index`` lies within ``R`` of the box ``[low, high]``
        (a point unless a planar base moves it), or None when no bound is known (a free-flyer on the chain)."""
        model, limits = self.model, self.motion.planar_boxes
        geometry = self.assembled.collision.geometryObjects[index]
        centre, radius = self._sphere(index)
        reach = float(np.linalg.norm(geometry.placement.act(centre))) + radius
        joint = geometry.parentJoint
        while self.rigid_root[joint] != 0:
            kind = model.joints[joint].shortname()
            if joint in limits and model.parents[joint] == 0:
                origin = model.jointPlacements[joint].translation
                low, high = limits[joint]
                return np.r_[low, origin[2]], np.r_[high, origin[2]], reach
            if kind.startswith(_PRISMATIC):
                i = model.idx_qs[joint]
                reach += max(abs(model.lowerPositionLimit[i]), abs(model.upperPositionLimit[i]))
            elif not kind.startswith(_ROTATIONS):
                return None
            reach += float(np.linalg.norm(model.jointPlacements[joint].translation))
            joint = model.parents[joint]
        origin = self.data.oMi[joint].translation.copy()
        return origin, origin, reach


def self_pair_cache_key(assembled: AssembledModel, robot: str, own: list[tuple[int, int]],
                        urdf_text: str, samples: int = SELF_PAIR_SAMPLES,
                        seed: int = SELF_PAIR_SEED,
                        always: float = ALWAYS_COLLIDING_FRACTION) -> str:
    """Key of the cached self pairs of ``robot``: a hash of everything that decides them.

    The robot's kinematics, joint limits and collision shapes (its URDF text and the bytes
    of every collision mesh it loads, with their scale), the pairs sampled (by geometry
    name), the sampler's settings (sample count, seed, always-colliding fraction) and the
    cache format. Any change gives another key, hence a fresh computation.
    """
    geoms = assembled.collision.geometryObjects
    owner = Ownership("robot", robot)
    meshes = []
    for g in geoms:
        if assembled.ownership[g.name] != owner:
            continue
        path = Path(g.meshPath) if g.meshPath else None
        readable = path is not None and path.is_file()
        content = hashlib.sha256(path.read_bytes()).hexdigest() if readable else ""
        meshes.append([g.name, content, [float(x) for x in g.meshScale]])
    description = {
        "format": _CACHE_FORMAT,
        "urdf": hashlib.sha256(urdf_text.encode()).hexdigest(),
        "meshes": meshes,
        "pairs": [[geoms[a].name, geoms[b].name] for a, b in own],
        "samples": int(samples), "seed": int(seed), "always_colliding_fraction": float(always),
    }
    return hashlib.sha256(json.dumps(description, sort_keys=True).encode()).hexdigest()[:24]


def _cached_self_pairs(assembled, robot, own, urdf_text) -> set[tuple[str, str]]:
    key = self_pair_cache_key(assembled, robot, own, urdf_text)
    path = cache_dir() / f"{key}.json"
    prefix = f"{robot}/"
    if path.is_file():
        try:
            names = json.loads(path.read_text())
            return {(prefix + a, prefix + b) for a, b in names}
        except (ValueError, TypeError):
            pass  # a corrupted cache is recomputed
    disabled = _SelfPairSampler(assembled, robot, own).disabled(SELF_PAIR_SAMPLES, SELF_PAIR_SEED,
                                                                ALWAYS_COLLIDING_FRACTION)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(sorted([a[len(prefix):], b[len(prefix):]] for a, b in disabled)))
    os.replace(tmp, path)
    return disabled
