"""The installed wheel works outside the source tree: package data, not checkout paths.

The package (``pyproject.toml``, ``README.md``, ``taskc/``) is copied without the
checkout's top-level ``templates``/``schemas``/``specs`` symlinks, built into a wheel,
installed with ``pip --target`` into a temporary directory, and run with that directory
first on ``PYTHONPATH`` from a working directory outside the repository.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(args: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=120,
                          check=False)


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(site directory, environment, working directory) of taskc installed from its wheel."""
    base = tmp_path_factory.mktemp("install")
    source = base / "source"
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, source / name)
    shutil.copytree(ROOT / "taskc", source / "taskc",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info"))
    dist = base / "dist"
    built = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                  "--no-index", "-q", "-w", str(dist), str(source)], cwd=base, env=dict(os.environ))
    assert built.returncode == 0, built.stderr
    wheel, = dist.glob("taskc-*.whl")
    site = base / "site"
    done = _run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "-q",
                 "--target", str(site), str(wheel)], cwd=base, env=dict(os.environ))
    assert done.returncode == 0, done.stderr
    env = dict(os.environ, PYTHONPATH=str(site))
    work = base / "work"
    work.mkdir()
    return site, env, work


def _taskc(installed, *args: str) -> subprocess.CompletedProcess:
    _, env, work = installed
    return _run([sys.executable, "-m", "taskc", *args], cwd=work, env=env)


def test_the_installed_package_is_imported_not_the_checkout(installed):
    site, env, work = installed
    code = ("import taskc, taskc.data as d; "
            "print(taskc.__file__); print(d.templates_dir()); print(d.checkout_root())")
    probe = _run([sys.executable, "-c", code], cwd=work, env=env)
    assert probe.returncode == 0, probe.stderr
    module, templates, checkout = probe.stdout.split("\n")[:3]
    assert Path(module).is_relative_to(site) and not Path(module).is_relative_to(ROOT)
    assert sorted(p.name for p in Path(templates).glob("*.yaml")) == [
        "grasp.yaml", "lift.yaml", "loop.yaml", "other.yaml", "put.yaml", "release.yaml"]
    assert checkout == "None"


def test_installed_taskc_validates_plans_and_compiles_a_packaged_example(installed):
    site, _, work = installed
    spec = site / "taskc" / "data" / "specs" / "panda_pick_place.yaml"
    validated = _taskc(installed, "validate", str(spec))
    assert validated.returncode == 0, validated.stdout + validated.stderr
    assert "1 file valid" in validated.stdout

    planned = _taskc(installed, "plan", str(spec), "-o", "plan.json", "--seed", "0",
                     "--timeout", "30")
    assert planned.returncode == 0, planned.stdout + planned.stderr
    compiled = _taskc(installed, "compile", "plan.json", "-o", "bundle")
    assert compiled.returncode == 0, compiled.stdout + compiled.stderr
    manifest = json.loads((work / "bundle" / "manifest.json").read_text())
    sources = [Path(p) for p in manifest["templates"].values()]
    assert sources and all(p.is_relative_to(site / "taskc" / "data" / "templates") for p in sources)


def test_installed_taskc_checks_its_packaged_schemas(installed):
    site = installed[0]
    checked = _taskc(installed, "schema", "--check")
    assert checked.returncode == 0, checked.stdout + checked.stderr
    assert str(site / "taskc" / "data" / "schemas") in checked.stdout

    printed = _taskc(installed, "schema", "--path")
    assert printed.returncode == 0, printed.stderr
    path = Path(printed.stdout.strip())
    assert path == site / "taskc" / "data" / "schemas" / "taskc-spec.schema.json"
    assert json.loads(path.read_text())["title"] == "taskc spec"

    refused = _taskc(installed, "schema")
    assert refused.returncode == 2 and "-o DIR" in refused.stderr


def test_a_checkout_reads_and_writes_the_package_data_of_its_source_tree():
    from taskc.data import checkout_root, schemas_dir, specs_dir, templates_dir

    assert checkout_root() == ROOT
    for name, directory in (("schemas", schemas_dir()), ("specs", specs_dir()),
                            ("templates", templates_dir())):
        assert directory == ROOT / "taskc" / "data" / name
        assert (ROOT / name).is_symlink() and (ROOT / name).resolve() == directory
