"""The one exception hierarchy of taskc.

Every error a user can cause derives from :class:`TaskcError` and carries a
message that names the thing that is wrong and what to do about it. The CLI
catches :class:`TaskcError` and prints it without a traceback; anything else is
a bug in taskc.
"""

from __future__ import annotations

from dataclasses import dataclass, field


def describe_os_error(error: OSError) -> str:
    """``"No such file or directory (/path)"``: what an :class:`OSError` says, and on which path(s)."""
    what = error.strerror or str(error) or type(error).__name__
    paths = [str(p) for p in (error.filename, error.filename2) if p is not None]
    return f"{what} ({' -> '.join(paths)})" if paths else what


class TaskcError(Exception):
    """Base class of every error taskc reports to a user."""

    #: Exit code the CLI uses for this error.
    exit_code: int = 1


@dataclass(frozen=True)
class SpecIssue:
    """One problem found in a spec file.

    ``path`` is the dotted location inside the document
    (``objects[0].handles[1].clearance``); ``line``/``column`` are 1-based and
    ``None`` when the problem has no single position (e.g. a missing file).
    """

    file: str
    line: int | None
    column: int | None
    path: str
    message: str
    hint: str | None = None
    severity: str = "error"  # "error" or "warning"

    def format(self) -> str:
        where = self.file
        if self.line is not None:
            where += f":{self.line}"
            if self.column is not None:
                where += f":{self.column}"
        text = f"{where}: {self.severity}: "
        if self.path:
            text += f"{self.path}: "
        text += self.message
        if self.hint:
            text += f" ({self.hint})"
        return text

    def to_dict(self) -> dict:
        return {
            "file": self.file,
            "line": self.line,
            "column": self.column,
            "path": self.path,
            "message": self.message,
            "hint": self.hint,
            "severity": self.severity,
        }


@dataclass
class SpecError(TaskcError):
    """A spec (or template) file is invalid; holds every issue found, not the first only."""

    issues: list[SpecIssue] = field(default_factory=list)

    def __str__(self) -> str:
        return "\n".join(i.format() for i in self.issues if i.severity == "error")


class ResolveError(TaskcError):
    """A URDF, mesh or package path could not be found; the message lists where we looked."""


class WorldError(TaskcError):
    """The world model could not be built from a (valid) spec."""


class GraphError(TaskcError):
    """The constraint graph is unusable (no reachable state, no goal state, ...)."""


class PlanningError(TaskcError):
    """The planner found no path; the message carries its statistics."""


class ArtifactError(TaskcError):
    """An artifact on disk (graph, plan, bundle) is missing, corrupted, foreign or of another version."""


class CompileError(TaskcError):
    """A plan could not be compiled into a controller bundle."""
