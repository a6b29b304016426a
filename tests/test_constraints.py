"""Every constraint's analytical Jacobian against central finite differences at random configurations."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from taskc.graph.constraints import Placement, RelativePose, _SurfacePair


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """The pick-and-place Panda plus a tray whose top face supports the cube (a moving support)."""
    from taskc.world import build_world

    base = tmp_path_factory.mktemp("constraints")
    spec = {
        "version": 1, "name": "constraints",
        "robots": [{"name": "panda", "urdf": "pybullet_data:franka_panda/panda.urdf",
                    "locked_joints": {"panda_finger_joint1": 0.04},
                    "grippers": [{"name": "gripper", "link": "panda_hand", "pose": {"position": [0, 0, 0.105]}}]}],
        "objects": [
            {"name": "cube", "shape": {"type": "box", "size": [0.05, 0.05, 0.05]},
             "handles": [{"name": "h", "pose": {"rpy": [3.0, 0.2, 0.4]}, "approach_axis": [0, 0, 1]},
                         {"name": "axis", "mask": [True, True, True, False, True, True]}],
             "contact_surfaces": [
                 {"name": "bottom", "polygon": [[-0.025, -0.025, -0.025], [-0.025, 0.025, -0.025],
                                                [0.025, 0.025, -0.025], [0.025, -0.025, -0.025]]},
                 {"name": "side", "polygon": [[0.025, -0.025, -0.025], [0.025, 0.025, -0.025],
                                              [0.025, 0.025, 0.025], [0.025, -0.025, 0.025]]}]},
            {"name": "tray", "shape": {"type": "box", "size": [0.2, 0.2, 0.02]},
             "contact_surfaces": [{"name": "top", "polygon": [[-0.1, -0.1, 0.01], [0.1, -0.1, 0.01],
                                                              [0.1, 0.1, 0.01], [-0.1, 0.1, 0.01]]},
                                  {"name": "bottom", "polygon": [[-0.1, -0.1, -0.01], [-0.1, 0.1, -0.01],
                                                                 [0.1, 0.1, -0.01], [0.1, -0.1, -0.01]]}]}],
        "environment": {"contact_surfaces": [{"name": "table", "polygon": [[0.2, -0.6, 0], [0.8, -0.6, 0],
                                                                            [0.8, 0.6, 0], [0.2, 0.6, 0]]}]},
        "task": {"initial": {"objects": {"cube": {"pose": {"position": [0.5, 0, 0.025]}},
                                         "tray": {"pose": {"position": [0.5, 0.3, 0.01]}}}},
                 "goal": {"objects": {}}},
    }
    path = base / "spec.yaml"
    path.write_text(json.dumps(spec, indent=1))
    return build_world(path)


def finite_differences(constraint, model, q, eps=1e-6):
    J = np.zeros((constraint.dim, model.nv))
    for i in range(model.nv):
        step = np.zeros(model.nv)
        step[i] = eps
        plus = constraint.value(pin.integrate(model, q, step))
        minus = constraint.value(pin.integrate(model, q, -step))
        J[:, i] = constraint.difference(plus, minus) / (2 * eps)
    return J


def constraints_of(world):
    m = world.model
    g = world.grippers["panda/gripper"].frame_id
    h = world.handles["cube/h"].frame_id
    axis = world.handles["cube/axis"]
    s = world.surfaces
    table = _SurfacePair("cube/bottom", "env/table", s["cube/bottom"].frame_id, s["env/table"].frame_id,
                         s["env/table"].vertices_2d, False)
    on_tray = _SurfacePair("cube/bottom", "tray/top", s["cube/bottom"].frame_id, s["tray/top"].frame_id,
                           s["tray/top"].vertices_2d, True)
    side = _SurfacePair("cube/side", "env/table", s["cube/side"].frame_id, s["env/table"].frame_id,
                        s["env/table"].vertices_2d, False)
    grasp = RelativePose("grasp", m, g, h, kind="grasp")
    pregrasp = RelativePose("pregrasp", m, g, h, target=pin.SE3(np.eye(3), np.array([0, 0, 0.07])))
    masked = RelativePose("masked", m, g, axis.frame_id, mask=axis.mask)
    place = Placement("place", m, "cube", [table], 1e-4)
    tray = Placement("on-tray", m, "cube", [on_tray], 1e-4)
    multi = Placement("multi", m, "cube", [table, side], 1e-4)
    preplace = Placement("preplace", m, "cube", [table], 0.05, kind="preplacement")
    return [grasp, pregrasp, masked, masked.complement("masked/complement"), place, tray, preplace,
            place.complement("place/complement"), tray.complement("tray/complement"),
            multi.complement("multi/complement")]


def near_configuration(world, rng):
    """Random arm, cube near the table and tray (so that every placement branch is exercised)."""
    q = world.random_configuration(rng)
    cube, tray = world.objects["cube"].q_slice, world.objects["tray"].q_slice
    q[cube.start:cube.start + 3] = [rng.uniform(0.0, 1.0), rng.uniform(-0.8, 0.8), rng.uniform(-0.05, 0.2)]
    q[tray.start:tray.start + 3] = [0.5, 0.3, 0.01]
    return q


def rotation_angle(constraint, q) -> float:
    """Angle of the relative rotation of a relative-pose constraint (0 for other kinds)."""
    if not isinstance(constraint, RelativePose):
        return 0.0
    data = constraint._updated(q)
    aMb = data.oMf[constraint.frame_a].actInv(data.oMf[constraint.frame_b])
    return float(np.linalg.norm(pin.log3((constraint.target_inverse * aMb).rotation)))


def sample(world, constraint, rng):
    """A configuration away from the log's singularity at angle pi (where finite differences break down)."""
    while True:
        q = near_configuration(world, rng)
        if rotation_angle(constraint, q) < np.pi - 0.1:
            return q


def test_jacobians_match_finite_differences(world):
    rng = np.random.default_rng(0)
    for constraint in constraints_of(world):
        for _ in range(15):
            q = sample(world, constraint, rng)
            analytic = constraint.jacobian(q)
            assert analytic.shape == (constraint.dim, world.nv)
            numeric = finite_differences(constraint, world.model, q)
            scale = max(1.0, np.abs(numeric).max())
            assert np.abs(analytic - numeric).max() / scale < 1e-6, constraint.name


def test_jacobians_of_a_built_graph(world):
    """Every constraint the builder registers, at random configurations."""
    from taskc.graph import build_graph

    graph = build_graph(world, prune=False)
    rng = np.random.default_rng(1)
    assert {"place_cube", "preplace_cube", "place_cube/complement", "panda/gripper grasps cube/h",
            "panda/gripper pregrasps cube/axis", "panda/gripper grasps cube/axis/complement"} <= set(graph.constraints)
    for constraint in graph.constraints.values():
        for _ in range(5):
            q = sample(world, constraint, rng)
            numeric = finite_differences(constraint, world.model, q)
            scale = max(1.0, np.abs(numeric).max())
            assert np.abs(constraint.jacobian(q) - numeric).max() / scale < 1e-6, constraint.name


def test_values_have_their_meaning(world):
    grasp, _, masked, masked_c, place, _, preplace, place_c, _, _ = constraints_of(world)
    q = world.initial_configuration()
    assert np.linalg.norm(place.error(q)) < 2e-4  # cube resting on the table, margin 1e-4
    assert abs(place.value(q)[0] + 1e-4) < 1e-9
    assert np.isclose(preplace.value(q)[0], -0.05)  # this preplacement is 0.05 above the table plane
    lifted = q.copy()
    lifted[world.objects["cube"].q_slice.start + 2] += 0.05
    assert np.linalg.norm(preplace.error(lifted)) < 1e-9
    assert np.allclose(place_c.value(lifted), place_c.value(q))  # a vertical lift keeps the leaf
    far = q.copy()
    far[world.objects["cube"].q_slice.start] = 1.5  # 0.7 m beyond the table's edge at x = 0.8
    assert np.isclose(place.value(far)[3], 0.7)
    # the grasp value is the SE(3) log of the handle in the gripper frame
    hand, handle = world.frame_pose(q, "panda/gripper"), world.frame_pose(q, "cube/h")
    assert np.allclose(grasp.value(q), pin.log6(hand.actInv(handle)).vector)
    # a handle free about its x axis: rotating the cube about that axis changes only the complement
    aligned = q.copy()
    axis_pose = world.frame_pose(q, "cube/axis")
    cube = world.object_pose(q, "cube")
    for angle in (0.0, 0.7):
        turned = cube * pin.SE3(pin.rpy.rpyToMatrix(angle, 0, 0), np.zeros(3))
        world.set_object_pose(aligned, "cube", turned)
        target = world.frame_pose(aligned, "cube/axis")
        assert np.allclose(target.translation, axis_pose.translation)
        hand_to_handle = world.frame_pose(aligned, "panda/gripper").actInv(target)
        assert masked.dim == 5 and masked_c.dim == 1
        assert np.isclose(masked_c.value(aligned)[0], pin.log3(hand_to_handle.rotation)[0])
