"""The planner's sphere bounds (:meth:`SphereBounds.lower_bounds`) evaluate only the entries the
pairs use: they equal the all-spheres x all-solids product they replace (written out below as the
reference) and stay below coal's distance, on scenes with meshes, boxes and cylinders (the
Panda's box scene) and with a hundred boxes on locked joints (HPP's PR2 in its kitchen)."""

from __future__ import annotations

import sysconfig
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from taskc.plan.bounds import SphereBounds
from taskc.world import build_world

ROOT = Path(__file__).resolve().parent.parent
ERD = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data"
HPP_SHARE = ROOT / "benchmarks" / "hpp_peer" / ".venv-hpp" / "lib" / "python3.11" / "site-packages" / "cmeel.prefix"
PR2 = pytest.param("hpp_benchmark/pr2_two_hand.yaml", marks=pytest.mark.skipif(
    not (ERD.is_dir() and (HPP_SHARE / "share" / "hpp_tutorial").is_dir()),
    reason="needs example-robot-data and hpp_tutorial's kitchen (benchmarks/hpp_peer/setup_hpp_venv.sh)"))


@pytest.fixture(scope="module", params=["hpp_panda_box.yaml", PR2])
def bounds(request) -> SphereBounds:
    return SphereBounds(build_world(ROOT / "specs" / request.param))


def _configurations(world, count: int, seed: int) -> list[np.ndarray]:
    """Random robot configurations, objects at their initial placements."""
    rng = np.random.default_rng(seed)
    q0 = world.initial_configuration()
    out = []
    for _ in range(count):
        q = world.random_configuration(rng)
        for info in world.objects.values():
            q[info.q_slice] = q0[info.q_slice]
        out.append(q)
    return out


def _dense_reference(b: SphereBounds, q: np.ndarray) -> np.ndarray:
    """Every sphere centre in the world, every centre in every solid's frame (the product of all
    spheres with all solids), then each entry picked from those: the evaluation the sparse one
    replaced."""
    H = b._joint_placements(q)
    C = np.einsum("sij,sj->is", H.take(b._sphere_slot, axis=0)[:, :3, :], b._c_h)  # (3, spheres)
    values = [np.linalg.norm(C[:, b.ss_a] - C[:, b.ss_b], axis=0) - b.ss_sum_r]
    S = H.take(b._solid_slot, axis=0) @ b._solid_placement
    local = np.einsum("nji,jns->nis", S[:, :3, :3], C[:, None, :] - S[:, :3, 3].T[:, :, None])
    solids = np.r_[[_solid_index(b, g) for g in np.r_[b.sb_g, b.sc_g]]].astype(int)
    p = np.abs(local[solids, :, np.r_[b.sb_s, b.sc_s].astype(int)]).T  # (3, entries)
    p[0] = np.where(b._is_cyl, np.hypot(p[0], p[1]), p[0])
    values.append(np.linalg.norm(np.maximum(p - b._solid_half, 0.0), axis=0) - b._solid_r)
    out = np.full(b.n_pairs, -np.inf)
    out[b._start_pair] = np.minimum.reduceat(np.concatenate(values), b._starts)
    return out


def _solid_index(b: SphereBounds, g: int) -> int:
    return sorted(set(b.sb_g.tolist()) | set(b.sc_g.tolist())).index(int(g))


def test_sparse_entries_equal_the_dense_product(bounds):
    assert len(bounds.sb_s) and len(bounds.sc_s) and len(bounds.ss_a)  # every kind of entry
    for q in _configurations(bounds.world, 10, seed=3):
        np.testing.assert_allclose(bounds.lower_bounds(q), _dense_reference(bounds, q), rtol=0, atol=1e-12)


def test_sparse_bounds_stay_below_coals_distance(bounds):
    world = bounds.world
    cm = world.collision_model
    gdata, data = pin.GeometryData(cm), world.model.createData()
    proven = 0
    configurations = _configurations(world, 8, seed=4)
    for q in configurations:
        lb = bounds.lower_bounds(q)
        pin.updateGeometryPlacements(world.model, data, cm, gdata, q)
        pin.computeCollisions(cm, gdata, False)
        pin.computeDistances(cm, gdata)
        for k, (d, c) in enumerate(zip(gdata.distanceResults, gdata.collisionResults, strict=True)):
            assert lb[k] <= (0.0 if c.isCollision() else d.min_distance + 1e-9), cm.collisionPairs[k]
            proven += bool(lb[k] > 0)
    assert proven > 0.5 * len(configurations) * bounds.n_pairs  # and they prove most pairs free


def _model_arrays(b: SphereBounds) -> dict[str, np.ndarray]:
    return {k: v for k, v in vars(b).items() if isinstance(v, np.ndarray)}


def test_cached_mesh_covers_equal_fresh_ones(bounds, monkeypatch):
    """A second model of the same world takes its mesh covers from the process's cache
    (:func:`~taskc.plan.bounds.object_spheres`): every array equals a model covered afresh."""
    from taskc.plan import bounds as module

    cached = SphereBounds(bounds.world)
    assert any(key[1] for key in module._MESH_COVERS)  # the meshes were cached (by their file)
    monkeypatch.setattr(module, "_MESH_COVERS", {})
    fresh = SphereBounds(bounds.world)
    a, b = _model_arrays(cached), _model_arrays(fresh)
    assert a.keys() == b.keys()
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_entries_pair_every_sphere_of_one_side_with_every_sphere_or_the_solid_of_the_other(bounds):
    """The vectorized entry layout against the loops it replaced: each pair's entries in pair
    order, every (sphere of a, sphere of b), or every sphere of the covered side with the solid."""
    b = bounds
    spheres_of = [np.flatnonzero(b.sphere_geom == g).tolist() for g in range(len(b.geom_joint))]
    ends = np.r_[b._starts[1:], len(b.ss_a) + len(b._solid_r)]
    pair_of = np.repeat(b._start_pair, ends - b._starts).tolist()
    n_ss, n_box = len(b.ss_a), len(b.sb_s)
    got = list(zip(pair_of[:n_ss], b.ss_a.tolist(), b.ss_b.tolist(), strict=True))
    want = [(k, sa, sb) for k in dict.fromkeys(pair_of[:n_ss])
            for sa in spheres_of[b.pairs[k][0]] for sb in spheres_of[b.pairs[k][1]]]
    assert got == want
    for pairs, spheres, solids in ((pair_of[n_ss:n_ss + n_box], b.sb_s, b.sb_g),
                                   (pair_of[n_ss + n_box:], b.sc_s, b.sc_g)):
        got = list(zip(pairs, spheres.tolist(), solids.tolist(), strict=True))
        want = []
        for k, solid in dict.fromkeys(zip(pairs, solids.tolist(), strict=True)):
            other = b.pairs[k][1] if solid == b.pairs[k][0] else b.pairs[k][0]
            want += [(k, s, solid) for s in spheres_of[other]]
        assert got == want


def test_motion_matrix_equals_the_per_pair_loop(bounds):
    """The vectorized motion bounds, against the loop over pairs they replaced: per pair and
    joint moving exactly one of its bodies, that body's reach (at least 1 if prismatic)."""
    from taskc.plan.context import PlanningContext
    from taskc.plan.validation import PathValidator

    world, model = bounds.world, bounds.model
    validator = PathValidator(PlanningContext(world), 0.01)
    object_joint = {info.joint_id: name for name, info in world.objects.items()}
    leaves = [None, *({name: gripper} for name in world.objects for gripper in world.grippers)]
    for grasped in leaves:
        validator.use_leaf(grasped)
        active = validator._active.copy()
        radii = bounds._object_radii()
        columns = [bounds._column(bounds._body(g, grasped or {}, object_joint, radii), object_joint)
                   for g in range(len(bounds.geom_joint))]
        want = np.zeros((model.nv, bounds.n_pairs))
        for k in np.flatnonzero(active).tolist():
            a, b = bounds.pairs[k]
            for own, other in ((columns[a], columns[b]), (columns[b], columns[a])):
                for j, reach in own.items():
                    if j not in other:
                        rows = slice(model.idx_vs[j], model.idx_vs[j] + model.nvs[j])
                        want[rows, k] += reach if bounds._is_revolute(j) else max(reach, 1.0)
        want[~world.active_v] = 0.0
        np.testing.assert_array_equal(bounds.motion_matrix(grasped, active), want)
