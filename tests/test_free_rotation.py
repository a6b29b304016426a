"""A handle free to turn about every axis (a sphere on a magnet, mask = position only): its grasp's
complement holds the whole rotation vector, a leaf parameter, and must hold at angle pi too, where
``log3`` jumps between ``pi a`` and ``-pi a`` (HPP's construction set puts a sphere there)."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from taskc.graph.constraints import RelativePose
from taskc.graph.projector import Projector

AXIS = np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0)  # not a coordinate axis: a row-wise wrap fails


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    from taskc.world import build_world

    spec = {
        "version": 1, "name": "free-rotation",
        "robots": [{"name": "panda", "urdf": "pybullet_data:franka_panda/panda.urdf",
                    "locked_joints": {"panda_finger_joint1": 0.04},
                    "grippers": [{"name": "gripper", "link": "panda_hand",
                                  "pose": {"position": [0, 0, 0.105]}}]}],
        "objects": [{"name": "ball", "shape": {"type": "sphere", "radius": 0.025},
                     "handles": [{"name": "magnet", "mask": [True, True, True, False, False, False]}]}],
        "task": {"initial": {"objects": {"ball": {"pose": {"position": [0.5, 0, 0.025]}}}},
                 "goal": {"objects": {}}},
    }
    path = tmp_path_factory.mktemp("free_rotation") / "spec.yaml"
    path.write_text(json.dumps(spec, indent=1))
    return build_world(path)


def _complement(world) -> RelativePose:
    grasp = RelativePose("grasp", world.model, world.grippers["panda/gripper"].frame_id,
                         world.handles["ball/magnet"].frame_id, mask=world.handles["ball/magnet"].mask)
    complement = grasp.complement("grasp/complement")
    assert complement.free_rotation and complement.dim == 3
    return complement


def _held(world, q, rotation: np.ndarray) -> np.ndarray:
    """``q`` with the ball at the gripper's origin, turned by ``rotation`` in the gripper frame."""
    q = q.copy()
    hand = world.frame_pose(q, "panda/gripper")
    world.set_object_pose(q, "ball", hand * pin.SE3(rotation, np.zeros(3)))
    return q


def test_a_ball_turned_by_pi_stays_on_its_leaf_when_carried(world):
    complement = _complement(world)
    rng = np.random.default_rng(0)
    q0 = _held(world, world.initial_configuration(), pin.exp3(np.pi * AXIS))
    rhs = complement.rhs_of(q0)
    for _ in range(200):  # the arm moves, the ball keeps its pose in the gripper
        q = _held(world, world.random_configuration(rng), pin.exp3(np.pi * AXIS))
        assert np.linalg.norm(complement.error(q, rhs)) < 1e-9
    # and a real turn about any axis is measured as such, also across the branch cut
    for _ in range(20):
        turn = pin.exp3(rng.normal(size=3) * 0.02)
        q = _held(world, world.initial_configuration(), pin.exp3(np.pi * AXIS) @ turn)
        assert np.isclose(np.linalg.norm(complement.error(q, rhs)), np.linalg.norm(pin.log3(turn)))


def test_jacobian_is_the_errors_near_pi(world):
    """Central differences of the error (``difference(value(q + e), value(q - e)) / 2e``)."""
    complement = _complement(world)
    rng = np.random.default_rng(1)
    for angle in (0.3, np.pi - 1e-3, np.pi):
        q = _held(world, world.random_configuration(rng), pin.exp3(angle * AXIS))
        numeric = np.zeros((3, world.nv))
        for i in range(world.nv):
            step = np.zeros(world.nv)
            step[i] = 1e-6
            plus = complement.value(pin.integrate(world.model, q, step))
            minus = complement.value(pin.integrate(world.model, q, -step))
            numeric[:, i] = complement.difference(plus, minus) / 2e-6
        assert np.abs(complement.jacobian(q) - numeric).max() < 1e-5


def test_newton_returns_on_a_leaf_at_pi(world):
    complement = _complement(world)
    rng = np.random.default_rng(2)
    q0 = _held(world, world.initial_configuration(), pin.exp3(np.pi * AXIS))
    rhs = complement.rhs_of(q0)
    projector = Projector(world)
    for _ in range(20):
        q = _held(world, world.initial_configuration(), pin.exp3(np.pi * AXIS) @ pin.exp3(rng.normal(size=3) * 0.3))
        result = projector.project(q, [(complement, rhs)])
        assert result.success
        hand = world.frame_pose(result.q, "panda/gripper")
        turned = hand.actInv(world.object_pose(result.q, "ball")).rotation
        assert np.linalg.norm(pin.log3(pin.exp3(np.pi * AXIS).T @ turned)) < 1e-4
