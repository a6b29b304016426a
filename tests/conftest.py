"""Shared fixtures: example specs and their worlds (built once per session)."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SPECS = ROOT / "specs"

_CACHE_ROOT: str | None = None


def pytest_configure(config):
    """Run the session (and the CLIs it starts) with an empty cache directory of its own, so that
    no test reads what an earlier run or the user's ``~/.cache/taskc`` holds (set before
    collection: some modules build worlds when imported)."""
    global _CACHE_ROOT
    _CACHE_ROOT = tempfile.mkdtemp(prefix="taskc-test-cache-")
    os.environ["TASKC_CACHE_DIR"] = _CACHE_ROOT


def pytest_unconfigure(config):
    if _CACHE_ROOT is not None:
        shutil.rmtree(_CACHE_ROOT, ignore_errors=True)


@pytest.fixture(scope="session")
def pick_place_spec() -> Path:
    return SPECS / "panda_pick_place.yaml"


@pytest.fixture(scope="session")
def pick_place_bundle(tmp_path_factory, pick_place_spec):
    """The example pick-and-place planned (seed 0) and compiled, with its world (read-only)."""
    from taskc.control import compile_bundle, write_bundle
    from taskc.control.bundle import load_bundle
    from taskc.graph import build_graph
    from taskc.plan.planner import plan_spec
    from taskc.world import build_world

    directory = tmp_path_factory.mktemp("pick_place_bundle")
    outcome = plan_spec(pick_place_spec, directory / "plan.json", seed=0)
    assert outcome.success
    world = build_world(pick_place_spec)
    bundle = load_bundle(write_bundle(compile_bundle(outcome.plan, build_graph(world), world=world),
                                      directory / "bundle"))
    return world, bundle


@pytest.fixture(scope="session")
def pick_place_world(pick_place_spec):
    from taskc.world import build_world

    return build_world(pick_place_spec)


EXAMPLES = sorted(p.stem for p in SPECS.glob("*.yaml"))


@pytest.fixture(scope="session")
def real_plans(tmp_path_factory):
    """spec name -> (world, graph, :class:`~taskc.plan.artifact.Plan`), planned once per session, seed 0.

    None: no plan."""
    from taskc.graph import build_graph
    from taskc.plan.planner import plan_spec
    from taskc.world import build_world

    out = {}
    directory = tmp_path_factory.mktemp("plans")
    for name in EXAMPLES:
        spec = SPECS / f"{name}.yaml"
        outcome = plan_spec(spec, directory / f"{name}.plan.json", seed=0)
        if not outcome.success:
            out[name] = None
            continue
        world = build_world(spec)
        out[name] = (world, build_graph(world), outcome.plan)
    return out
