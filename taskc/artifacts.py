"""What every taskc artifact file shares: a ``format`` name and a ``version`` checked on reading.

Plans (``taskc-plan``), bundle manifests (``taskc-bundle``) and graphs (``taskc-graph``)
are JSON objects whose ``format`` and ``version`` keys say what they are; a reader
refuses anything else with one message naming the file, what was found and what to do.
"""

from __future__ import annotations

from pathlib import Path

from taskc.errors import ArtifactError


def check_format(document, path: str | Path, expected_format: str, expected_version: int, what: str,
                 remedy: str) -> dict:
    """``document`` if it is a ``expected_format`` object of ``expected_version``, else :class:`ArtifactError`.

    ``what`` names the artifact in messages (``"plan file"``, ``"bundle manifest"``);
    ``remedy`` says how to make a readable one (``"re-run `taskc plan`"``).
    """
    if not isinstance(document, dict) or document.get("format") != expected_format:
        found = document.get("format") if isinstance(document, dict) else type(document).__name__
        raise ArtifactError(f"{path}: not a taskc {what} (format {found!r}, expected {expected_format!r})")
    if document.get("version") != expected_version:
        raise ArtifactError(f"{path}: {what} version {document.get('version')!r} is not supported by this taskc "
                            f"(reads version {expected_version}); {remedy}")
    return document
