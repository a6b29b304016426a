"""The on-disk cache of sampled self pairs: its key covers what decides its content, tests use a
temporary directory."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import pytest

from taskc.spec.loader import load_spec
from taskc.world import build_world
from taskc.world.build import Ownership, assemble
from taskc.world.collision import (
    ALWAYS_COLLIDING_FRACTION,
    SELF_PAIR_SAMPLES,
    SELF_PAIR_SEED,
    cache_dir,
    candidate_pairs,
    self_pair_cache_key,
)


@pytest.fixture()
def panda(pick_place_spec):
    """(assembled model, the Panda's own candidate pairs, its URDF text), assembled afresh."""
    document = load_spec(pick_place_spec)
    assembled = assemble(document.spec, document.base_dir)
    geoms = assembled.collision.geometryObjects
    owner = Ownership("robot", "panda")
    own = [(a, b) for a, b in candidate_pairs(assembled)
           if assembled.ownership[geoms[a].name] == owner == assembled.ownership[geoms[b].name]]
    return assembled, own, assembled.urdf_paths["panda"].read_text()


def test_the_test_session_caches_in_a_temporary_directory(pick_place_world):
    root = Path(tempfile.gettempdir()).resolve()
    assert root in cache_dir().resolve().parents
    assert Path.home() / ".cache" not in cache_dir().resolve().parents
    assert any(cache_dir().glob("*.json"))  # the session's worlds were built through it


def test_key_changes_with_every_input(panda, tmp_path):
    assembled, own, urdf = panda
    def key_of(own=own, urdf=urdf, **settings):
        return self_pair_cache_key(assembled, "panda", own, urdf, **settings)

    key = key_of()
    assert key == key_of(own=list(own))  # a pure function
    others = {
        "samples": key_of(samples=SELF_PAIR_SAMPLES + 1),
        "seed": key_of(seed=SELF_PAIR_SEED + 1),
        "threshold": key_of(always=ALWAYS_COLLIDING_FRACTION - 0.05),
        "urdf": key_of(urdf=urdf.replace("<robot", "<!-- edited -->\n<robot", 1)),
        "pairs": key_of(own=own[:-1]),
    }
    # a collision mesh whose content changes (same URDF text): point one geometry to an edited copy
    panda_geometries = [g for g in assembled.collision.geometryObjects
                        if assembled.ownership[g.name] == Ownership("robot", "panda")]
    geometry = next(g for g in panda_geometries if os.path.isfile(g.meshPath))
    edited = tmp_path / Path(geometry.meshPath).name
    edited.write_bytes(Path(geometry.meshPath).read_bytes() + b"\n# edited\n")
    geometry.meshPath = str(edited)
    others["mesh"] = key_of()
    assert all(other != key for other in others.values()), others
    assert len(set(others.values())) == len(others)


def test_a_cached_result_is_what_the_world_uses(pick_place_spec, tmp_path, monkeypatch):
    """Under its key, the cache file decides which self pairs are dropped (here: none, then one)."""
    monkeypatch.setenv("TASKC_CACHE_DIR", str(tmp_path))
    world = build_world(pick_place_spec)
    assert world.pair_report["never_or_always_colliding"] > 0
    (cached,) = cache_dir().glob("*.json")
    assert cached.parent == tmp_path / "collision-pairs"
    dropped = json.loads(cached.read_text())
    cached.write_text(json.dumps([]))
    assert build_world(pick_place_spec).pair_report["never_or_always_colliding"] == 0
    cached.write_text(json.dumps(dropped[:1]))
    assert build_world(pick_place_spec).pair_report["never_or_always_colliding"] == 1
