"""Commands on spec files: ``taskc validate``, ``taskc schema``."""
from taskc.cli.app import app  # noqa: F401
