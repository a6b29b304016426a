"""Positioned issues of one spec file, collected by every check of :mod:`taskc.spec`."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from taskc.errors import ResolveError, SpecIssue
from taskc.spec.resolve import resolve_path
from taskc.spec.yamlsource import DocPath, SourceMap, dotted


@dataclass
class Report:
    """Collects positioned issues for one spec file."""

    file: str
    source_map: SourceMap
    issues: list[SpecIssue] = field(default_factory=list)

    def error(self, path: DocPath, message: str, hint: str | None = None, *, at_key: bool = False) -> None:
        self._add(path, message, hint, "error", at_key)

    def warning(self, path: DocPath, message: str, hint: str | None = None, *, at_key: bool = False) -> None:
        self._add(path, message, hint, "warning", at_key)

    def _add(self, path: DocPath, message: str, hint: str | None, severity: str, at_key: bool) -> None:
        where = self.source_map.key(path) if at_key else self.source_map.value(path)
        self.issues.append(SpecIssue(
            self.file, where.line if where else None, where.column if where else None,
            dotted(path), message, hint, severity))


def resolve_reported(ref: str, base_dir: Path, package_dirs: list[str], what: str, path: DocPath,
                     report: Report) -> Path | None:
    """The file ``ref`` names, or None after reporting at ``path`` why it cannot be found."""
    try:
        return resolve_path(ref, base_dir, package_dirs, what=what)
    except ResolveError as error:
        report.error(path, str(error))
        return None
