"""Commands on spec files: ``taskc validate`` and ``taskc schema``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from taskc.cli.app import app, guarded, print_json
from taskc.data import checkout_root, schemas_dir
from taskc.errors import SpecError, SpecIssue
from taskc.spec.loader import load_spec
from taskc.spec.schema import SCHEMA_FILENAME, schema_text, spec_schema_path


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
    """File name -> text of every JSON Schema generated from the models (spec files, controller
    templates, plan files, bundle manifests, faults files, run reports)."""
    from taskc.control import bundle
    from taskc.control.templates import TEMPLATE_SCHEMA_FILENAME, template_schema_text
    from taskc.plan import artifact
    from taskc.run import report
    from taskc.run.fault_ranges import RANGES_SCHEMA_FILENAME, ranges_schema_text
    from taskc.run.faults import FAULTS_SCHEMA_FILENAME, faults_schema_text

    return {SCHEMA_FILENAME: schema_text(), TEMPLATE_SCHEMA_FILENAME: template_schema_text(),
            artifact.SCHEMA_FILENAME: artifact.plan_schema_text(),
            bundle.SCHEMA_FILENAME: bundle.bundle_schema_text(),
            FAULTS_SCHEMA_FILENAME: faults_schema_text(),
            report.SCHEMA_FILENAME: report.report_schema_text(),
            RANGES_SCHEMA_FILENAME: ranges_schema_text()}


def _default_schema_dir(check: bool) -> Path:
    """Where ``taskc schema`` writes or checks without ``-o``: the packaged schema directory.

    Checking works anywhere (an installed taskc compares against its own files); writing
    only in a checkout, where that directory is the source tree's ``taskc/data/schemas``.
    """
    if not check and checkout_root() is None:
        raise typer.BadParameter("this taskc is installed, not run from a checkout: its packaged "
                                 "schemas are not rewritten; pass `-o DIR` to write them elsewhere",
                                 param_hint="-o")
    return schemas_dir()


@app.command()
def schema(
    output_dir: Annotated[Path | None, typer.Option(
        "-o", "--output", help="Directory to write into (default: the checkout's schema directory).")] = None,
    check: Annotated[bool, typer.Option(
        "--check", help="Write nothing; exit 1 if a file is stale (default: the packaged files).")] = False,
    path: Annotated[bool, typer.Option(
        "--path", help="Print the installed spec schema's absolute path (for `$schema` modelines).")] = False,
) -> None:
    """Write the JSON Schemas of spec files, controller templates and artifacts (draft-07, for editors)."""
    with guarded():
        if path:
            typer.echo(spec_schema_path())
            return
        directory = output_dir if output_dir is not None else _default_schema_dir(check)
        schemas = generated_schemas()
        if check:
            stale = [name for name, text in schemas.items()
                     if not (directory / name).is_file()
                     or (directory / name).read_text(encoding="utf-8") != text]
            for name in stale:
                typer.echo(f"{directory / name} is stale or missing: run `taskc schema -o {directory}`",
                           err=True)
            if stale:
                raise typer.Exit(1)
            typer.echo(f"{', '.join(str(directory / n) for n in schemas)} up to date")
            return
        directory.mkdir(parents=True, exist_ok=True)
        for name, text in schemas.items():
            (directory / name).write_text(text, encoding="utf-8")
            typer.echo(f"wrote {directory / name}")
