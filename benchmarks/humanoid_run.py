"""Run a legged bundle in PyBullet (taskc.run.legged) and write its report and plots.

    nice -n 10 .venv/bin/python benchmarks/humanoid_run.py BUNDLE_DIR -o out/humanoid-run [--vision none]

Prints the summary: fall (cause, time) or none, the objects' final errors from their goal, the
base's drift, simulated and wall-clock time, then one line per segment (how its relative-pose task
was measured, its true error at the end, how far the soles have slid since the start).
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
    parser.add_argument("--vision", choices=("oracle", "none"), default="oracle")
    args = parser.parse_args()
    report = run_legged_bundle(args.bundle, vision=args.vision)
    write_legged_report(report, args.out)
    summary = report.to_json()
    summary.pop("segments")
    print(json.dumps(summary, indent=1))
    for segment in report.segments:
        final = segment.get("final_true_position_m")
        task = "" if final is None else (f"final true error {final * 1e3:6.2f} mm "
                                         f"{segment['final_true_orientation_rad'] * 57.29578:5.2f} deg, ")
        drift = max(segment["sole_drift_m"].values()) * 1e3
        print(f"  {segment['index']:2d} {segment['kind']:8s} {segment['measurement']:10s} {task}"
              f"soles slid {drift:.1f} mm, base z {segment['base_height_m']:.3f} m")


if __name__ == "__main__":
    main()
