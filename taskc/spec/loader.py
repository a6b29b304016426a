"""Load a spec file: YAML (with positions) -> :class:`~taskc.spec.models.Spec`.

Minimal version; error reporting with positions is completed in the spec-validation work.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ruamel.yaml import YAML

from taskc.errors import SpecError, SpecIssue
from taskc.spec.models import Spec


@dataclass
class SpecDocument:
    """A loaded spec: the typed model, the file it came from, and warnings."""

    spec: Spec
    path: Path
    warnings: list[SpecIssue] = field(default_factory=list)

    @property
    def base_dir(self) -> Path:
        return self.path.parent


def load_spec(path: str | Path) -> SpecDocument:
    path = Path(path).resolve()
    yaml = YAML(typ="rt")
    with open(path) as stream:
        data = yaml.load(stream)
    try:
        spec = Spec.model_validate(data)
    except Exception as exc:  # noqa: BLE001 - replaced by the positioned loader
        raise SpecError(issues=[SpecIssue(str(path), None, None, "", str(exc))]) from None
    return SpecDocument(spec=spec, path=path)
