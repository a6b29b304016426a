"""``python -m taskc`` is the ``taskc`` command."""

from taskc.cli import app

app()
