"""Commands on spec files: ``taskc validate`` and ``taskc schema``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from taskc.cli.app import app, guarded, print_json
from taskc.errors import SpecError, SpecIssue
from taskc.spec.loader import load_spec
from taskc.spec.schema import SCHEMA_FILENAME, schema_text


def _check_file(path: Path) -> tuple[list[SpecIssue], list[SpecIssue]]:
    """(errors, warnings) of one spec file."""
    try:
        document = load_spec(path)
    except SpecError as error:
        issues = error.issues
    else:
        issues = document.warnings
    errors = [i for i in issues if i.severity == "error"]
    warnings = [i for i in issues if i.severity != "error"]
    return errors, warnings


def _plural(count: int, word: str) -> str:
    return f"{count} {word}{'' if count == 1 else 's'}"


@app.command()
def validate(
    specs: Annotated[list[Path], typer.Argument(metavar="SPEC", help="Spec files to check.")],
    json_output: Annotated[bool, typer.Option("--json", help="Print one JSON object instead of text.")] = False,
) -> None:
    """Check spec files: YAML, keys and types, URDF links and joints, names, geometry.

    Prints every issue as `file:line:col: error: path: message (hint)`. Exit code
    0 when every file is valid (warnings allowed), 1 when any is invalid or
    missing, 2 on a usage error.
    """
    with guarded(json_output):
        results = [(path, *_check_file(path)) for path in specs]
    invalid = [path for path, errors, _ in results if errors]
    if json_output:
        print_json({
            "ok": not invalid,
            "files": [
                {"file": str(path), "ok": not errors,
                 "errors": [i.to_dict() for i in errors], "warnings": [i.to_dict() for i in warnings]}
                for path, errors, warnings in results
            ],
        })
    else:
        for _, errors, warnings in results:
            for issue in sorted(errors + warnings, key=lambda i: (i.line or 0, i.column or 0)):
                typer.echo(issue.format())
        error_count = sum(len(errors) for _, errors, _ in results)
        warning_count = sum(len(warnings) for _, _, warnings in results)
        checked = _plural(len(results), "file")
        notes = f" ({_plural(warning_count, 'warning')})" if warning_count else ""
        if invalid:
            typer.echo(f"{_plural(error_count, 'error')}{notes} in {_plural(len(invalid), 'file')}"
                       f" of {checked} checked")
        else:
            typer.echo(f"{checked} valid{notes}")
    raise typer.Exit(1 if invalid else 0)


def generated_schemas() -> dict[str, str]:
    """File name -> text of every JSON Schema generated from the models (spec files, controller templates)."""
    from taskc.control.templates import TEMPLATE_SCHEMA_FILENAME, template_schema_text

    return {SCHEMA_FILENAME: schema_text(), TEMPLATE_SCHEMA_FILENAME: template_schema_text()}


@app.command()
def schema(
    output_dir: Annotated[Path, typer.Option("-o", "--output", help="Directory to write into.")] = Path("schemas"),
    check: Annotated[bool, typer.Option("--check", help="Write nothing; exit 1 if a file on disk is stale.")] = False,
) -> None:
    """Write the JSON Schemas of spec files and controller templates (draft-07, for editors) to OUTPUT/."""
    with guarded():
        schemas = generated_schemas()
        if check:
            stale = [name for name, text in schemas.items()
                     if not (output_dir / name).is_file() or (output_dir / name).read_text(encoding="utf-8") != text]
            for name in stale:
                typer.echo(f"{output_dir / name} is stale or missing: run `taskc schema -o {output_dir}`", err=True)
            if stale:
                raise typer.Exit(1)
            typer.echo(f"{', '.join(str(output_dir / n) for n in schemas)} up to date")
            return
        output_dir.mkdir(parents=True, exist_ok=True)
        for name, text in schemas.items():
            (output_dir / name).write_text(text, encoding="utf-8")
            typer.echo(f"wrote {output_dir / name}")
