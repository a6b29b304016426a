"""Files shipped inside the package: built-in controller templates, JSON Schemas, example specs.

They are package data, located through :mod:`importlib.resources`, so an installed taskc
(a wheel unpacked in site-packages) finds them exactly as a checkout does; nothing here
depends on where the source tree is. In a checkout, the top-level ``templates/``,
``schemas/`` and ``specs/`` are symlinks to these directories.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from taskc.errors import TaskcError


class PackageDataError(TaskcError):
    """taskc's own data files are not where the installed package should have them."""


def _data_dir(name: str) -> Path:
    resource = files(__name__) / name
    if not isinstance(resource, Path) or not resource.is_dir():
        raise PackageDataError(
            f"taskc's package data `{name}/` is missing ({resource}): reinstall taskc from a "
            "wheel or a checkout (`pip install taskc`, `pip install -e .`); a zipped install "
            "is not supported")
    return resource


def templates_dir() -> Path:
    """The built-in controller templates, one ``<kind>.yaml`` per transition kind."""
    return _data_dir("templates")


def schemas_dir() -> Path:
    """The generated JSON Schemas (spec, templates, artifacts) as shipped with this taskc."""
    return _data_dir("schemas")


def specs_dir() -> Path:
    """The example specs (``panda_pick_place.yaml``, ...)."""
    return _data_dir("specs")


def checkout_root() -> Path | None:
    """The source tree this taskc runs from (the directory of its ``pyproject.toml``), or ``None``.

    ``None`` for an installed wheel: its package data must not be rewritten in place.
    """
    package = files("taskc")
    if not isinstance(package, Path):
        return None
    root = package.resolve().parent
    return root if (root / "pyproject.toml").is_file() else None
