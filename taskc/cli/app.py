"""The typer application and the guard every command runs under.

Commands live in one module per stage (``spec_commands``, ``world_commands``, ...)
and register themselves on :data:`app`; this module knows none of them.

Every ``taskc`` process runs BLAS on one thread (``OPENBLAS_NUM_THREADS=1`` unless the
environment already sets it; this module is the first the CLI imports, before numpy is): the
planner's and checker's products are small and many, and OpenBLAS's threads made them up to 8-28
times slower on loaded cores (docs/planning.md, "BLAS threads"); plans are the same bytes either
way.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # read once, when numpy loads OpenBLAS

import json
import sys
from contextlib import contextmanager

import typer
from rich.console import Console
from rich.markup import escape

from taskc.errors import TaskcError, describe_os_error

app = typer.Typer(
    name="taskc",
    help="Declarative task compiler for robot manipulation: spec -> graph -> plan -> controller bundle.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

console = Console()
err_console = Console(stderr=True)


def _report(message: str, kind: str, json_output: bool) -> None:
    if json_output:
        print(json.dumps({"ok": False, "error": kind, "message": message}))
    else:
        err_console.print(f"[bold red]error[/]: {escape(message)}", highlight=False, markup=True, soft_wrap=True)


@contextmanager
def guarded(json_output: bool = False):
    """Turn a user error into one clear message and its exit code (never a traceback).

    :class:`TaskcError` carries its own message and exit code; an :class:`OSError` (an
    output directory that cannot be created, a file that cannot be read) is reported with
    its path and exit code 1. Anything else is a bug and keeps its traceback.
    """
    try:
        yield
    except TaskcError as error:
        _report(str(error), type(error).__name__, json_output)
        raise typer.Exit(error.exit_code) from None
    except OSError as error:
        _report(f"{describe_os_error(error)}: check that the path exists, is of the right kind and is writable",
                "OSError", json_output)
        raise typer.Exit(1) from None
    except KeyboardInterrupt:
        err_console.print("interrupted")
        raise typer.Exit(130) from None


def print_json(obj) -> None:
    """One JSON object on stdout, for scripts."""
    sys.stdout.write(json.dumps(obj, indent=2, sort_keys=False) + "\n")
