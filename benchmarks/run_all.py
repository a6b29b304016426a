"""Run every benchmark of the project, one after the other, and print their figures.

Usage: ``python benchmarks/run_all.py [--quick]`` (``make bench`` calls it).
Each benchmark is a script of its own that prints its table; this only sequences
them with the same interpreter and reports which failed. ``--quick`` passes
``--quick`` to the scripts that accept it (fewer runs, for a smoke check).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: (script, arguments) in the order they run; HPP's race last, it builds its own venv.
BENCHMARKS = [
    ("graph_build.py", []),
    ("compile_bench.py", []),
    ("plan_bench.py", []),
    ("ompl_free_motion.py", []),
    ("run_bench.py", []),
    ("run_evidence.py", []),
    ("hpp_peer/race.py", ["--scene", "all", "--seeds", "20"]),
]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer runs per benchmark")
    args = parser.parse_args()
    failures = []
    for script, extra in BENCHMARKS:
        path = HERE / script
        if not path.is_file():
            print(f"== {script}: missing, skipped")
            continue
        command = [sys.executable, str(path), *extra, *(["--quick"] if args.quick else [])]
        print(f"== {script}", flush=True)
        start = time.perf_counter()
        result = subprocess.run(command, cwd=HERE.parent, check=False)  # failures are collected, not raised
        print(f"== {script}: exit {result.returncode} after {time.perf_counter() - start:.1f} s", flush=True)
        if result.returncode != 0:
            failures.append(script)
    if failures:
        print("failed: " + ", ".join(failures))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
