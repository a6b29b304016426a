"""``taskc init``: write a starting spec that validates and plans as written."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from taskc.cli.app import app, guarded
from taskc.errors import SpecError
from taskc.spec.loader import load_spec
from taskc.spec.starter import BUILT_IN, Starter, StarterError, spec_name, starter_text


def _starter(robot: str, spec: Path) -> Starter:
    """The built-in robot called ``robot``, else the robot of the URDF file at that path."""
    if robot in BUILT_IN:
        return BUILT_IN[robot]
    urdf = Path(robot)
    if urdf.suffix.lower() != ".urdf" or not urdf.is_file():
        raise StarterError(f"unknown robot `{robot}`: give one of {', '.join(BUILT_IN)} "
                           "or the path of a URDF file")
    from taskc.world.reach import starter_for_urdf  # Pinocchio: only for this case

    return starter_for_urdf(urdf, spec)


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
            raise StarterError(f"{spec} exists: pass --force to overwrite it, or give another name")
        text = starter_text(_starter(robot, spec), spec_name(spec.stem))
        spec.parent.mkdir(parents=True, exist_ok=True)
        spec.write_text(text, encoding="utf-8")
        typer.echo(f"wrote {spec} ({robot})")
        try:
            load_spec(spec)
        except SpecError as error:
            typer.echo(str(error), err=True)
            raise StarterError(f"{spec} was written but does not validate here: see above") \
                from None
        typer.echo(f"next: taskc validate {spec}; taskc plan {spec} -o plan.json")
