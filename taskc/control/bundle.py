"""Controller bundles on disk: a versioned JSON manifest plus one ``.npz`` of references per segment.

Layout of a bundle directory::

    manifest.json          {"format": "taskc-bundle", "version": 1, ...} (schemas/taskc-bundle.schema.json)
    segments/000.npz       t, q, posture__<robot>, task<i>__T_a_b (see docs/controllers.md)
    segments/001.npz
    ...

The manifest lists every data file with its size and sha256. A bundle is written
into a temporary sibling directory and moved into place with ``os.replace``, so a
reader sees either the old bundle or the whole new one. :func:`load_bundle` refuses
a missing, truncated, altered, foreign or other-version bundle with an
:class:`~taskc.errors.ArtifactError` naming what is wrong.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from taskc.artifacts import check_format
from taskc.control.compiler import BUNDLE_FORMAT, BUNDLE_VERSION, CompiledBundle
from taskc.errors import ArtifactError, describe_os_error

MANIFEST = "manifest.json"


@dataclass
class Bundle:
    """A loaded bundle: the manifest and the arrays of each segment (by data file name)."""

    path: Path
    manifest: dict
    arrays: dict[str, dict[str, np.ndarray]]

    @property
    def segments(self) -> list[dict]:
        return self.manifest["segments"]

    def segment_arrays(self, index: int) -> dict[str, np.ndarray]:
        return self.arrays[self.segments[index]["data"]]


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue()


def write_bundle(bundle: CompiledBundle, directory: str | Path) -> Path:
    """Write ``bundle`` to ``directory`` atomically (an existing bundle there is replaced)."""
    directory = Path(directory).resolve()
    if directory.exists() and not directory.is_dir():
        raise ArtifactError(f"{directory} exists and is not a directory")
    if directory.is_dir() and any(directory.iterdir()) and not (directory / MANIFEST).is_file():
        raise ArtifactError(f"{directory} is a non-empty directory that is not a bundle; refusing to replace it")
    try:
        directory.parent.mkdir(parents=True, exist_ok=True)
        temporary = Path(tempfile.mkdtemp(prefix=f".{directory.name}.", dir=directory.parent))
        os.chmod(temporary, 0o755)
    except OSError as error:
        raise ArtifactError(f"cannot write the bundle {directory}: cannot create a directory beside it: "
                            f"{describe_os_error(error)}") from None
    try:
        files = {}
        for name, arrays in bundle.arrays.items():
            data = _npz_bytes(arrays)
            target = temporary / name
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
            files[name] = {"sha256": _sha256(data), "bytes": len(data), "arrays": sorted(arrays)}
        manifest = dict(bundle.manifest)
        manifest["files"] = files
        (temporary / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")
        if directory.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{directory.name}.old.", dir=directory.parent))
            os.replace(directory, old / "bundle")
            os.replace(temporary, directory)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(temporary, directory)
    except OSError as error:
        shutil.rmtree(temporary, ignore_errors=True)
        raise ArtifactError(f"cannot write the bundle {directory}: {describe_os_error(error)}") from None
    except BaseException:
        shutil.rmtree(temporary, ignore_errors=True)
        raise
    return directory


def read_manifest(directory: str | Path) -> dict:
    """The manifest of the bundle in ``directory``, checked for format and version."""
    directory = Path(directory)
    if not directory.exists():
        raise ArtifactError(f"bundle {directory} not found")
    if not directory.is_dir():
        raise ArtifactError(f"{directory} is not a bundle directory (a bundle is a directory with {MANIFEST})")
    path = directory / MANIFEST
    if not path.is_file():
        raise ArtifactError(f"{directory} is not a bundle: {MANIFEST} is missing")
    try:
        manifest = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ArtifactError(f"{path} is not valid JSON ({error}); the bundle is corrupted") from None
    check_format(manifest, path, BUNDLE_FORMAT, BUNDLE_VERSION, "bundle manifest",
                 "recompile the plan with `taskc compile`")
    for key in ("segments", "files", "robots", "control", "q_names"):
        if key not in manifest:
            raise ArtifactError(f"{path}: the manifest has no `{key}`; the bundle is corrupted")
    return manifest


def load_bundle(directory: str | Path) -> Bundle:
    """Load and verify a bundle: manifest format and version, every data file present, intact, hashed."""
    directory = Path(directory)
    manifest = read_manifest(directory)
    arrays = {}
    for name, info in manifest["files"].items():
        path = directory / name
        if not path.is_file():
            raise ArtifactError(f"bundle {directory}: data file {name} is missing")
        data = path.read_bytes()
        if len(data) != info.get("bytes"):
            raise ArtifactError(f"bundle {directory}: data file {name} is truncated or altered "
                                f"({len(data)} bytes, the manifest says {info.get('bytes')})")
        if _sha256(data) != info.get("sha256"):
            raise ArtifactError(f"bundle {directory}: data file {name} does not match its sha256 in the manifest")
        try:
            with np.load(io.BytesIO(data), allow_pickle=False) as npz:
                arrays[name] = {key: npz[key] for key in npz.files}
        except (zipfile.BadZipFile, ValueError, OSError, EOFError) as error:
            raise ArtifactError(f"bundle {directory}: data file {name} is not a readable .npz ({error})") from None
        missing = set(info.get("arrays", [])) - set(arrays[name])
        if missing:
            raise ArtifactError(f"bundle {directory}: data file {name} lacks arrays {sorted(missing)}")
    for segment in manifest["segments"]:
        if segment.get("data") not in arrays:
            raise ArtifactError(f"bundle {directory}: segment {segment.get('index')} refers to "
                                f"{segment.get('data')!r}, which the manifest does not list")
    return Bundle(directory, manifest, arrays)
