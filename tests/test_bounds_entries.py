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
