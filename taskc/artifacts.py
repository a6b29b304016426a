"""What every taskc artifact file shares: an atomic write, one JSON reader, a ``format`` and ``version`` check.

Plans (``taskc-plan``), bundle manifests (``taskc-bundle``) and graphs (``taskc-graph``)
are JSON objects whose ``format`` and ``version`` keys say what they are; a reader
refuses anything else with one message naming the file, what was found and what to do.
Every artifact is written with :func:`write_atomically`, so a reader never sees half a file,
and read with :func:`read_json_artifact` (missing, not JSON, truncated, NaN: one message each).
"""

from __future__ import annotations

import json
import os
import re
import tempfile
from pathlib import Path
from typing import Any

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


def refuse_non_finite(path: Path, text: str, what: str, remedy: str):
    """A ``json.loads`` ``parse_constant`` hook refusing ``NaN`` / ``Infinity`` with its line and column.

    taskc never writes them, so one means the file is corrupted.
    """

    def refuse(constant: str):
        match = re.search(rf"(?<![\w\"]){re.escape(constant)}(?![\w\"])", text)
        offset = match.start() if match else 0
        line = text.count("\n", 0, offset) + 1
        column = offset - (text.rfind("\n", 0, offset) + 1) + 1
        raise ArtifactError(f"{path}:{line}:{column}: non-finite number `{constant}` in the {what} (taskc "
                            f"never writes one: the file is corrupted); {remedy}")

    return refuse


def read_json_artifact(path: Path, what: str, remedy: str) -> Any:
    """The JSON document in ``path``; :class:`ArtifactError` if missing, unreadable, not JSON or non-finite."""
    if path.is_dir():
        raise ArtifactError(f"{path} is a directory, not a {what}")
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ArtifactError(f"{path}: no such {what}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ArtifactError(f"{path}: unreadable ({error})") from None
    try:
        return json.loads(text, parse_constant=refuse_non_finite(path, text, what, remedy))
    except json.JSONDecodeError as error:
        raise ArtifactError(f"{path}: not JSON, truncated or corrupted ({error.msg} at line {error.lineno} "
                            f"column {error.colno}); {remedy}") from None
    except RecursionError:
        raise ArtifactError(f"{path}: arrays or objects nested too deeply (taskc never writes that: the file "
                            f"is corrupted); {remedy}") from None
