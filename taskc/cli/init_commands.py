"""``taskc init``: write a starting spec that validates and plans as written."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from taskc.cli.app import app, guarded
from taskc.errors import SpecError, TaskcError
from taskc.spec.loader import load_spec
from taskc.spec.starter import BUILT_IN, spec_name, starter_text


class InitError(TaskcError):
    """``taskc init`` cannot write the spec asked for."""


@app.command()
def init(
    spec: Annotated[Path, typer.Argument(metavar="SPEC", help="The spec file to write.")],
    robot: Annotated[str, typer.Option(
        "--robot", metavar="panda|kuka|ur5|URDF",
        help="A built-in robot, or the path of your robot's URDF file.")] = "panda",
    force: Annotated[bool, typer.Option("--force", help="Overwrite SPEC if it exists.")] = False,
) -> None:
    """Write a starting spec: a robot and its gripper, a cube on a table, moved from A to B.

    Its `$schema` line is the installed schema's absolute path (`taskc schema --path`),
    so editors complete keys wherever the file is. Then: `taskc validate SPEC`,
    `taskc plan SPEC -o plan.json`.
    """
    with guarded():
        if spec.exists() and not force:
            raise InitError(f"{spec} exists: pass --force to overwrite it, or give another file name")
        if robot not in BUILT_IN:
            raise InitError(f"unknown robot `{robot}`: give one of {', '.join(BUILT_IN)} "
                            "or the path of a URDF file")
        text = starter_text(BUILT_IN[robot], spec_name(spec.stem))
        spec.parent.mkdir(parents=True, exist_ok=True)
        spec.write_text(text, encoding="utf-8")
        typer.echo(f"wrote {spec} ({robot})")
        try:
            load_spec(spec)
        except SpecError as error:
            typer.echo(str(error), err=True)
            raise InitError(f"{spec} was written but does not validate here: see above") from None
        typer.echo(f"next: taskc validate {spec}; taskc plan {spec} -o plan.json")
