"""The paper's Figs. 8 and 9 on the box flip (issue 10): which transitions servo, and the approach.

    python benchmarks/box_flip_figures.py -o docs/img                 # rendered vision, seed 0
    python benchmarks/box_flip_figures.py -o out --vision oracle --seed 3

Plans ``specs/dual_panda_box_flip.yaml`` with the seed, compiles it and runs it with the box
1.5 cm / 10 deg off its spec pose (``box_pose_error.yaml`` below: there is something for the
approach to correct, as on the real robot). Prints the Fig. 8 sequence as a Markdown table (from
the run report: each segment's transition, kind, whether visual servoing ran and why, from the
bundle) and writes ``box_flip_fig9.png``: the linear and angular error of the first grasp's
visual-servoing task (the approach to the box, Fig. 9's "first red transition") over time, as
the controller measured it and as it truly was, with the task's gain and the camera's rate.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from run_evidence import bundle_for  # noqa: E402

BOX_POSE_ERROR = ("version: 1\nfaults:\n  - {type: object_pose_error, object: box, offset_m: [0.015, 0.0, 0.0], "
                  "rotation_deg: [0.0, 0.0, 10.0]}\n")


def fig8_table(report, bundle) -> str:
    """The segments of the run as a Markdown table (paper Fig. 8: red arrows are VS transitions)."""
    rows = ["| segment | transition | kind | visual servoing | why (compiler) | state reached |",
            "|---|---|---|---|---|---|"]
    for segment, compiled in zip(report.segments, bundle.segments, strict=True):
        reason = compiled.visual_servoing.reason.replace("|", "\\|")
        rows.append(f"| {segment.index} | `{segment.transition.replace('|', '∣')}` | {segment.kind} | "
                    f"{'**yes**' if segment.visual_servoing else 'no'} | {reason} | "
                    f"`{(segment.state_reached or '').replace('|', '∣')}` |")
    return "\n".join(rows)


def fig9_plot(log, bundle, report, path: Path) -> str:
    """Linear and angular error of the first grasp's VS task over time; returns the caption's facts."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grasp = next(s for s in log.segments if s.kind == "grasp" and s.visual_servoing)
    compiled = bundle.segments[grasp.index]
    task = next(t for t in compiled.tasks if getattr(t, "measurement", None) == "vision")
    samples = np.array(grasp.task_errors[task.name])
    t = samples[:, 0] - grasp.t_start
    rate = report.settings.camera_rates_hz.get(task.visual_servoing.camera)
    fig, (linear, angular) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    linear.plot(t, samples[:, 1] * 1e3, label="measured (controller)")
    linear.plot(t, samples[:, 3] * 1e3, "--", label="true (simulation)")
    linear.set_ylabel("linear error (mm)")
    angular.plot(t, np.degrees(samples[:, 2]), label="measured (controller)")
    angular.plot(t, np.degrees(samples[:, 4]), "--", label="true (simulation)")
    angular.set_ylabel("angular error (deg)")
    angular.set_xlabel(f"time since segment {grasp.index} started (s)")
    linear.legend()
    fig.suptitle(f"Box flip, segment {grasp.index} ({grasp.kind}, {task.relation}): gain {task.gain:g}/s, "
                 f"camera {rate:g} Hz, {report.settings.vision} vision", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return (f"segment {grasp.index}, task `{task.name}` ({task.priority}), gain {task.gain:g}/s, camera "
            f"{task.visual_servoing.camera} at {rate:g} Hz; error at start {samples[0, 3] * 1e3:.1f} mm / "
            f"{np.degrees(samples[0, 4]):.1f} deg, at the end {samples[-1, 3] * 1e3:.2f} mm / "
            f"{np.degrees(samples[-1, 4]):.2f} deg (true)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", type=Path, required=True)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--vision", choices=["render", "oracle"], default="render")
    args = parser.parse_args(argv)
    from taskc.control.bundle import load_bundle
    from taskc.run.runner import RunOptions, run_bundle

    args.output.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        bundle_dir = bundle_for("dual_panda_box_flip", args.seed, directory)
        faults = directory / "box_pose_error.yaml"
        faults.write_text(BOX_POSE_ERROR)
        result = run_bundle(bundle_dir, RunOptions(seed=args.seed, vision=args.vision, faults_file=faults),
                            directory / "run")
        bundle = load_bundle(bundle_dir)
        report = result.report
        print(f"run: {'success' if report.success else report.failure}; box "
              + ", ".join(f"{o.position_error_m * 1e3:.2f} mm / {np.degrees(o.angle_error_rad):.2f} deg"
                          for o in report.objects))
        print(fig8_table(report, bundle))
        print(fig9_plot(result.log, bundle, report, args.output / "box_flip_fig9.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
