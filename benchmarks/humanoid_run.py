"""Run a legged bundle in PyBullet (taskc.run.legged) and write its report and plot.

    nice -n 10 .venv/bin/python benchmarks/humanoid_run.py BUNDLE_DIR -o out/humanoid-run

Prints the summary: fall (cause, time) or none, the objects' final errors from their goal, the
base's drift, simulated and wall-clock time.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def main() -> None:
    from taskc.run.legged import run_legged_bundle, write_legged_report

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bundle", type=Path)
    parser.add_argument("-o", "--out", type=Path, default=Path("out/humanoid-run"))
    args = parser.parse_args()
    report = run_legged_bundle(args.bundle)
    write_legged_report(report, args.out)
    summary = report.to_json()
    summary.pop("segments")
    print(json.dumps(summary, indent=1))
    for segment in report.segments:
        print(f"  {segment['index']:2d} {segment['kind']:8s} worst task error "
              f"{segment['worst_task_position_error_m'] * 1e3:7.3f} mm, base z {segment['base_height_m']:.3f} m")


if __name__ == "__main__":
    main()
