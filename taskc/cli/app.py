"""The typer application and the guard every command runs under.

Commands live in one module per stage (``spec_commands``, ``world_commands``, ...)
and register themselves on :data:`app`; this module knows none of them.
"""

from __future__ import annotations

import json
import sys
from contextlib import contextmanager

import typer
from rich.console import Console

from taskc.errors import TaskcError

app = typer.Typer(
    name="taskc",
    help="Declarative task compiler for robot manipulation: spec -> graph -> plan -> controller bundle.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

console = Console()
err_console = Console(stderr=True)


@contextmanager
def guarded(json_output: bool = False):
    """Turn a :class:`TaskcError` into one clear message and its exit code (never a traceback)."""
    try:
        yield
    except TaskcError as error:
        if json_output:
            print(json.dumps({"ok": False, "error": type(error).__name__, "message": str(error)}))
        else:
            err_console.print(f"[bold red]error[/]: {error}", highlight=False, markup=True, soft_wrap=True)
        raise typer.Exit(error.exit_code) from None
    except KeyboardInterrupt:
        err_console.print("interrupted")
        raise typer.Exit(130) from None


def print_json(obj) -> None:
    """One JSON object on stdout, for scripts."""
    sys.stdout.write(json.dumps(obj, indent=2, sort_keys=False) + "\n")
