"""Command-line interface: a thin skin over the library API.

Each stage's commands live in their own module and register on the shared app.
"""

# The import order is the order of `taskc --help` (the pipeline's): keep it, not alphabetical.
from taskc.cli.app import app  # noqa: I001
from taskc.cli import init_commands  # noqa: F401  (registers init)
from taskc.cli import spec_commands  # noqa: F401  (registers validate, schema)
from taskc.cli import world_commands  # noqa: F401  (registers inspect, view)
from taskc.cli import graph_commands  # noqa: F401
from taskc.cli import compile_commands  # noqa: F401  (registers compile)
from taskc.cli import plan_commands  # noqa: F401  (registers plan, check, bench)
from taskc.cli import run_commands  # noqa: F401  (registers run)
from taskc.cli import campaign_commands  # noqa: F401  (registers campaign)

__all__ = ["app"]
