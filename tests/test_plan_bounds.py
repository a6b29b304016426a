"""Continuous validation: sphere lower bounds, per-pair motion bounds, path certification vs dense checks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from taskc.plan.bounds import SphereBounds
from taskc.plan.context import PlanningContext
from taskc.plan.validation import PathValidator

SPECS = Path(__file__).resolve().parents[1] / "specs"


@pytest.fixture(scope="module", params=["hpp_panda_box.yaml", "panda_pick_place.yaml"])
def world(request):
    from taskc.world import build_world

    return build_world(SPECS / request.param)


def _random_q(world, rng, q0):
    q = world.random_configuration(rng)
    for info in world.objects.values():
        q[info.q_slice] = q0[info.q_slice]
    return q


def test_sphere_bounds_never_exceed_the_distance(world):
    bounds = SphereBounds(world)
    cm = world.collision_model
    gdata = pin.GeometryData(cm)
    data = world.model.createData()
    rng = np.random.default_rng(0)
    q0 = world.initial_configuration()
    positive = 0
    for _ in range(25):
        q = _random_q(world, rng, q0)
        lb = bounds.lower_bounds(q)
        pin.updateGeometryPlacements(world.model, data, cm, gdata, q)
        pin.computeDistances(cm, gdata)
        pin.computeCollisions(cm, gdata, False)
        for k, (d, c) in enumerate(zip(gdata.distanceResults, gdata.collisionResults, strict=False)):
            if c.isCollision():
                assert lb[k] <= 0.0
            else:
                assert lb[k] <= d.min_distance + 1e-9
                positive += lb[k] > 0
    assert positive > 0.8 * 25 * len(cm.collisionPairs)  # and they are useful: most pairs proven free


def test_motion_bounds_hold(world):
    """Along a straight joint motion, no point of a pair's spheres moves more (relative to the other body)."""
    validator = PathValidator(PlanningContext(world), 0.01)
    validator.use_leaf({})
    M = validator._motion_matrix()
    bounds = validator.context.sphere_bounds
    model, data = world.model, world.model.createData()
    cm = world.collision_model
    gdata = pin.GeometryData(cm)
    rng = np.random.default_rng(1)
    q0 = world.initial_configuration()

    def sphere_points(q):
        pin.updateGeometryPlacements(model, data, cm, gdata, q)
        return [gdata.oMg[g] for g in range(len(cm.geometryObjects))]

    for _ in range(10):
        qa, qb = _random_q(world, rng, q0), _random_q(world, rng, q0)
        bound = np.abs(pin.difference(model, qa, qb)) @ M
        start = sphere_points(qa)
        for s in np.linspace(0.0, 1.0, 11)[1:]:
            now = sphere_points(pin.interpolate(model, qa, qb, s))
            for k, (a, b) in enumerate(bounds.pairs):
                if not validator._active[k]:
                    continue
                for sphere in np.flatnonzero(bounds.sphere_geom == a):
                    c = bounds.sphere_centre[sphere]
                    before = start[b].actInv(start[a].act(c))
                    after = now[b].actInv(now[a].act(c))
                    assert np.linalg.norm(after - before) <= s * bound[k] + 1e-9


def test_path_certification_agrees_with_dense_checks(world):
    validator = PathValidator(PlanningContext(world), 0.01)
    validator.use_leaf({})
    rng = np.random.default_rng(2)
    q0 = world.initial_configuration()
    free_paths = colliding = 0
    metric = validator.metric
    for _ in range(40):
        qa = _random_q(world, rng, q0)
        if not validator.is_free(qa):
            continue
        qb = pin.interpolate(world.model, qa, _random_q(world, rng, q0), 0.3)
        if not validator.is_free(qb):
            continue
        collides = validator.path_collision([qa, qb])
        if collides:
            colliding += 1
            continue
        free_paths += 1
        n = max(2, int(np.ceil(metric.distance(qa, qb) / 0.0025)))
        for s in np.linspace(0.0, 1.0, n + 1):
            assert validator.is_free(pin.interpolate(world.model, qa, qb, s)), "certified path collides"
    assert free_paths > 0 and colliding >= 0
