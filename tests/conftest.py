"""Shared fixtures: example specs and their worlds (built once per session)."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SPECS = ROOT / "specs"


@pytest.fixture(scope="session")
def pick_place_spec() -> Path:
    return SPECS / "panda_pick_place.yaml"


@pytest.fixture(scope="session")
def pick_place_world(pick_place_spec):
    from taskc.world import build_world

    return build_world(pick_place_spec)
