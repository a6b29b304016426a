"""Run a legged bundle in PyBullet (taskc.run.legged) and write its report and plots.

    nice -n 10 .venv/bin/python benchmarks/humanoid_run.py BUNDLE_DIR -o out/humanoid-run [--vision none]
        [--object-offset box:0.015,0.01,5]   # the box truly 1.5 cm forward, 1 cm left, turned 5 deg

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
    parser.add_argument("--object-offset", action="append", default=[], metavar="OBJECT:DX,DY,DYAW_DEG",
                        help="the object truly starts DX, DY (m, world) from where the plan has it, turned "
                             "DYAW_DEG about its vertical axis (the estimator believes the plan's pose)")
    args = parser.parse_args()
    report = run_legged_bundle(args.bundle, vision=args.vision, object_offsets=_offsets(args.object_offset))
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


def _offsets(items: list[str]) -> dict:
    """``OBJECT:DX,DY,DYAW_DEG`` -> object -> ``(R, t)``: a world translation, a yaw about the world's z turning
    the object about its own origin (:class:`taskc.run.legged.LeggedRunner`)."""
    import numpy as np
    import pinocchio as pin

    out = {}
    for item in items:
        name, _, values = item.partition(":")
        dx, dy, yaw = (float(v) for v in values.split(","))
        out[name] = pin.SE3(pin.utils.rpyToMatrix(0.0, 0.0, np.radians(yaw)), np.array([dx, dy, 0.0]))
    return out


if __name__ == "__main__":
    main()
