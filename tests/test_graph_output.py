"""`taskc graph` writes each output whole or not at all: a failure mid-write keeps the old file."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from typer.testing import CliRunner

from taskc import artifacts
from taskc.artifacts import write_atomically
from taskc.cli import app

SPEC = Path(__file__).resolve().parent.parent / "specs" / "panda_pick_place.yaml"
OUTPUTS = ("graph.json", "graph.dot", "graph.svg")


class _DiskFull(io.TextIOBase):
    """A stream that takes the first few characters written to it, then fails like a full disk."""

    def __init__(self, stream):
        self.stream = stream

    def write(self, content):
        self.stream.write(content[:10])
        self.stream.flush()
        raise OSError(28, "No space left on device")

    def close(self):
        self.stream.close()


def _fill_disk_at_write(monkeypatch, failing: int) -> None:
    """Make the ``failing``-th (0-based) atomic write fail midway; the ones before it succeed."""
    opened, calls = artifacts.os.fdopen, []

    def fdopen(*args, **kwargs):
        calls.append(None)
        stream = opened(*args, **kwargs)
        return _DiskFull(stream) if len(calls) == failing + 1 else stream

    monkeypatch.setattr(artifacts.os, "fdopen", fdopen)


def test_write_atomically_replaces_text_and_bytes(tmp_path):
    target = tmp_path / "deep" / "file.txt"
    assert write_atomically(target, "text\n") == target and target.read_text() == "text\n"
    write_atomically(target, b"\x89PNG\x00")
    assert target.read_bytes() == b"\x89PNG\x00"
    assert sorted(p.name for p in target.parent.iterdir()) == ["file.txt"]


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path, monkeypatch):
    _fill_disk_at_write(monkeypatch, 0)
    target = tmp_path / "file.txt"
    target.write_text("old content\n")
    with pytest.raises(OSError, match="No space left"):
        write_atomically(target, "new content, longer than ten characters\n")
    assert target.read_text() == "old content\n"
    assert [p.name for p in tmp_path.iterdir()] == ["file.txt"]


@pytest.mark.parametrize("failing", range(len(OUTPUTS)), ids=OUTPUTS)
def test_graph_command_failing_mid_write_keeps_the_old_output(tmp_path, monkeypatch, failing):
    for name in OUTPUTS:
        (tmp_path / name).write_text(f"old {name}\n")
    _fill_disk_at_write(monkeypatch, failing)
    result = CliRunner().invoke(app, ["graph", str(SPEC), "-o", str(tmp_path), "--no-prune"])
    assert result.exit_code == 1, result.output
    assert "No space left on device" in result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(OUTPUTS)  # no temporary left
    for name in OUTPUTS[:failing]:  # written before the failure: new and whole
        assert (tmp_path / name).read_text() != f"old {name}\n"
    for name in OUTPUTS[failing:]:  # the one that failed, and those never reached
        assert (tmp_path / name).read_text() == f"old {name}\n"


def test_graph_command_writes_every_output(tmp_path):
    result = CliRunner().invoke(app, ["graph", str(SPEC), "-o", str(tmp_path), "--no-prune"])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(OUTPUTS)
    assert (tmp_path / "graph.json").read_text().startswith("{")
    assert "digraph" in (tmp_path / "graph.dot").read_text()
    assert "<svg" in (tmp_path / "graph.svg").read_text()
