"""What every taskc artifact file shares: an atomic write, and a ``format`` and ``version`` check.

Plans (``taskc-plan``), bundle manifests (``taskc-bundle``) and graphs (``taskc-graph``)
are JSON objects whose ``format`` and ``version`` keys say what they are; a reader
refuses anything else with one message naming the file, what was found and what to do.
Every artifact is written with :func:`write_atomically`, so a reader never sees half a file.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from taskc.errors import ArtifactError


def write_atomically(path: str | Path, content: str | bytes) -> Path:
    """Write ``content`` (text, or bytes such as a PNG) to ``path``, all of it or none.

    The content goes to a temporary sibling file (same directory, so the same file
    system), which then replaces ``path`` with ``os.replace`` (atomic on POSIX and
    Windows); on any failure the temporary file is removed and ``path`` is left as it
    was. Returns ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(handle, "wb" if isinstance(content, bytes) else "w") as stream:
            stream.write(content)
        os.chmod(temporary, 0o644)
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.unlink(temporary)
        raise
    return path


def check_format(document, path: str | Path, expected_format: str, expected_version: int, what: str,
                 remedy: str) -> dict:
    """``document`` if it is a ``expected_format`` object of ``expected_version``, else :class:`ArtifactError`.

    ``what`` names the artifact in messages (``"plan file"``, ``"bundle manifest"``);
    ``remedy`` says how to make a readable one (``"re-run `taskc plan`"``).
    """
    if not isinstance(document, dict) or document.get("format") != expected_format:
        found = document.get("format") if isinstance(document, dict) else type(document).__name__
        raise ArtifactError(f"{path}: not a taskc {what} (format {found!r}, expected {expected_format!r})")
    if document.get("version") != expected_version or isinstance(document.get("version"), bool):
        raise ArtifactError(f"{path}: {what} version {document.get('version')!r} is not supported by this taskc "
                            f"(reads version {expected_version}); {remedy}")
    return document
