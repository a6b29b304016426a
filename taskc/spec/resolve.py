"""Resolution of model files named in a spec.

A reference is one of:

* a path, absolute or relative to the directory of the spec file;
* ``package://<pkg>/<rest>``, looked up as ``<dir>/<pkg>/<rest>`` for every
  directory of the search path (the robot's ``package_dirs``, then
  ``ROS_PACKAGE_PATH``, then example-robot-data's share directory when installed);
* ``pybullet_data:<rest>``: a file shipped by PyBullet (``franka_panda/panda.urdf``,
  ``kuka_iiwa/model.urdf``, ...);
* ``example-robot-data:<rest>``: a file of the ``robots`` directory of the
  example-robot-data package (``pip install taskc[robots]``).

Every failure raises :class:`~taskc.errors.ResolveError` listing the directories searched.
"""

from __future__ import annotations

import os
import sysconfig
from pathlib import Path

from taskc.errors import ResolveError

PYBULLET_PREFIX = "pybullet_data:"
ERD_PREFIX = "example-robot-data:"


def pybullet_data_dir() -> Path:
    import pybullet_data

    return Path(pybullet_data.getDataPath())


def example_robot_data_share() -> Path | None:
    """``<site-packages>/cmeel.prefix/share`` when example-robot-data is installed, else None."""
    share = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share"
    return share if (share / "example-robot-data").is_dir() else None


def search_dirs(base_dir: Path, package_dirs: list[str] = ()) -> list[Path]:
    """Directories in which ``package://`` URIs are looked up, in order."""
    dirs = [(base_dir / d).resolve() for d in package_dirs]
    dirs += [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    share = example_robot_data_share()
    if share is not None:
        dirs += [share, share / "example-robot-data" / "robots"]
    return dirs


def resolve_path(ref: str, base_dir: Path, package_dirs: list[str] = (), what: str = "file") -> Path:
    """Absolute path of the file ``ref`` names (see module docstring)."""
    if ref.startswith(PYBULLET_PREFIX):
        root = pybullet_data_dir()
        candidate = root / ref[len(PYBULLET_PREFIX):]
        if candidate.is_file():
            return candidate
        raise ResolveError(f"{what} `{ref}` not found in pybullet_data ({root}); "
                           f"pybullet ships e.g. franka_panda/panda.urdf, kuka_iiwa/model.urdf")
    if ref.startswith(ERD_PREFIX):
        share = example_robot_data_share()
        if share is None:
            raise ResolveError(f"{what} `{ref}` needs example-robot-data: run `pip install 'taskc[robots]'`")
        candidate = share / "example-robot-data" / "robots" / ref[len(ERD_PREFIX):]
        if candidate.is_file():
            return candidate
        raise ResolveError(f"{what} `{ref}` not found in {candidate.parent}")
    if ref.startswith("package://"):
        rest = ref[len("package://"):]
        dirs = search_dirs(base_dir, package_dirs)
        for d in dirs:
            if (d / rest).is_file():
                return (d / rest).resolve()
        searched = ", ".join(str(d) for d in dirs) or "(none: set package_dirs or ROS_PACKAGE_PATH)"
        raise ResolveError(f"{what} `{ref}` not found; searched: {searched}")
    path = Path(ref)
    if not path.is_absolute():
        path = base_dir / path
    if path.is_file():
        return path.resolve()
    raise ResolveError(f"{what} `{ref}` not found (looked for {path}); paths are relative to the spec file")


def mesh_package_dirs(urdf_path: Path, base_dir: Path, package_dirs: list[str] = ()) -> list[str]:
    """Directories to give Pinocchio so that the URDF's ``package://`` meshes resolve.

    pybullet_data's Panda names its meshes ``package://meshes/...`` relative to its
    own folder, so the URDF's directory and its parents are included.
    """
    dirs = [str(p) for p in search_dirs(base_dir, package_dirs)]
    dirs += [str(urdf_path.parent), str(urdf_path.parent.parent), str(urdf_path.parent.parent.parent)]
    return dirs


def resolve_urdf_mesh(filename: str, urdf_path: Path, dirs: list[str]) -> Path | None:
    """The file a URDF ``<mesh filename=...>`` names, found as Pinocchio finds it, or None.

    ``package://<rest>`` is looked up as ``<dir>/<rest>`` in ``dirs`` (see
    :func:`mesh_package_dirs`); ``file://`` and plain paths are taken relative to the URDF.
    """
    if filename.startswith("package://"):
        rest = filename[len("package://"):].lstrip("/")  # as Pinocchio: talos_full_v2 writes `package:///`
        return next((Path(d) / rest for d in dirs if (Path(d) / rest).is_file()), None)
    plain = Path(filename.removeprefix("file://"))
    candidate = plain if plain.is_absolute() else urdf_path.parent / plain
    return candidate if candidate.is_file() else None
