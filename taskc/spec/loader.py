"""Load a spec file: YAML text -> positioned data -> :class:`~taskc.spec.models.Spec` -> cross-checks.

:func:`load_spec` either returns a :class:`SpecDocument` (possibly with warnings)
or raises :class:`~taskc.errors.SpecError` holding every issue of the file, each
with ``file:line:column``, the dotted path and a hint. It raises nothing else on
bad input: unreadable, binary, empty or non-mapping files are issues too.

Stages, each reporting all its issues at once:

1. YAML syntax and duplicate keys (:mod:`taskc.spec.yamlsource`);
2. the pydantic models: types, ranges, unknown and missing keys (:mod:`taskc.spec.messages`);
3. cross-checks: files, URDF links and joints, names, references, geometry
   (:mod:`taskc.spec.crosscheck`), once the document has the right structure.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from pydantic import ValidationError

from taskc.errors import SpecError, SpecIssue
from taskc.spec.crosscheck import crosscheck
from taskc.spec.messages import show, validation_issues
from taskc.spec.models import Spec
from taskc.spec.yamlsource import SourceMap, dotted, line_column, parse_yaml


@dataclass
class SpecDocument:
    """A loaded spec: the typed model, the file it came from, warnings, and where each key is written."""

    spec: Spec
    path: Path
    warnings: list[SpecIssue] = field(default_factory=list)
    source_map: SourceMap = field(default_factory=SourceMap)

    @property
    def base_dir(self) -> Path:
        """Directory relative paths of the spec are resolved from."""
        return self.path.parent

    def location(self, path: tuple) -> str:
        """``file:line:column: dotted.path`` of the entry at document ``path`` (or its closest written ancestor).

        ``path`` mixes keys and list indices: ``("task", "goal", "objects", "cube")``.
        """
        position = self.source_map.key(tuple(path))
        where = str(self.path) if position is None else f"{self.path}:{position.line}:{position.column}"
        return f"{where}: {dotted(tuple(path))}"


def load_spec(path: str | Path) -> SpecDocument:
    """Read, validate and cross-check the spec file at ``path``."""
    path = Path(path)
    return load_spec_text(read_yaml_text(path, "a spec file"), path, file=str(path))


def read_yaml_text(path: Path, what: str) -> str:
    """The text of the YAML file ``path`` (``what`` it should be: ``"a spec file"``).

    A missing, unreadable or non-UTF-8 file raises :class:`SpecError` (UTF-8 errors with
    their line and column); a binary file's text is returned for the parser to refuse.
    """
    shown = str(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise SpecError(issues=[SpecIssue(shown, None, None, "", "file not found")]) from None
    except IsADirectoryError:
        raise SpecError(issues=[SpecIssue(shown, None, None, "", f"is a directory, not {what}")]) from None
    except OSError as error:
        raise SpecError(issues=[SpecIssue(shown, None, None, "", f"cannot read: {error.strerror}")]) from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        if b"\x00" in raw:  # binary: parse_yaml reports it at its first NUL character
            text = raw.decode("utf-8-sig", "replace")
        else:
            before = raw[:error.start].decode("utf-8", "replace")
            line, column = line_column(before, len(before))
            raise SpecError(issues=[SpecIssue(
                shown, line, column, "", f"not UTF-8 text: byte {raw[error.start]:#04x} cannot be decoded",
                hint="save the file as UTF-8")]) from None
    return text


def load_spec_text(text: str, path: str | Path, *, file: str | None = None) -> SpecDocument:
    """Validate spec ``text`` as if read from ``path`` (relative files resolve from its directory).

    ``file`` is the name issues carry (default: ``path`` as given).
    """
    path = Path(path)
    file = str(path) if file is None else file
    parsed = parse_yaml(text, file)
    if parsed.issues:
        raise SpecError(issues=parsed.issues)
    if not isinstance(parsed.data, dict):
        raise SpecError(issues=[SpecIssue(
            file, 1, 1, "", f"a spec must be a mapping of keys (`name:`, `robots:`, ...), got {show(parsed.data)}",
            hint="`taskc init my_spec.yaml` writes one to start from")])
    try:
        # Strict: YAML has real types, so `true` or "0.1" where a number belongs is a mistake.
        spec = Spec.model_validate(parsed.data, strict=True)
    except ValidationError as error:
        raise SpecError(issues=validation_issues(error, Spec, parsed.data, parsed.source_map, file)) from None
    issues = crosscheck(spec, path.resolve().parent, parsed.source_map, file)
    if any(issue.severity == "error" for issue in issues):
        raise SpecError(issues=issues)
    return SpecDocument(spec=spec, path=path.resolve(), warnings=issues, source_map=parsed.source_map)
