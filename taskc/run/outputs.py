"""What a run leaves in its directory: the report, the plots, the animation of the executed motion.

* ``report.json`` / ``report.md`` (:mod:`taskc.run.report`);
* ``vs_errors.png``: for every segment with a relative-pose task, the linear (mm) and
  angular (deg) error of ``T_a_b`` against its reference ``T*_a_b(t)`` over time, as the
  controller measured it (solid) and as it truly was in the simulation (dashed): the
  paper's Fig. 9;
* ``tracking.png``: the largest joint gap between the encoders and the plan, over time;
* ``run.html``: a standalone meshcat animation of the executed (simulated) motion.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from taskc.run.report import RunReport, write_report
from taskc.run.supervisor import RunLog
from taskc.world import World


def write_outputs(directory: Path, report: RunReport, log: RunLog, world: World,
                  html: bool = True) -> dict[str, Path]:
    """Write every output of a run into ``directory``; returns name -> path."""
    directory.mkdir(parents=True, exist_ok=True)
    report_json, report_md = write_report(directory, report)
    files = {"report.json": report_json, "report.md": report_md}
    files.update(plot_errors(directory, log))
    if html and len(log.trajectory) >= 2:
        from taskc.world.viewer import animation_html

        times = np.array([t for t, _ in log.trajectory])
        qs = np.array([q for _, q in log.trajectory])
        files["run.html"] = animation_html(world, times - times[0], qs, directory / "run.html", "collision")
    return files


def plot_errors(directory: Path, log: RunLog) -> dict[str, Path]:
    """``vs_errors.png`` (one row per segment with a relative-pose task) and ``tracking.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from taskc.artifacts import write_atomically

    files = {}
    rows = [(s, name, np.array(values)) for s in log.segments for name, values in s.task_errors.items() if values]
    if rows:
        figure, axes = plt.subplots(len(rows), 2, figsize=(10, 2.6 * len(rows)), squeeze=False)
        for (segment, name, values), (linear, angular) in zip(rows, axes, strict=False):
            t = values[:, 0] - segment.t_start
            what = "visual servoing" if segment.visual_servoing else "kinematic"
            linear.plot(t, values[:, 1] * 1e3, label="measured")
            linear.plot(t, values[:, 3] * 1e3, "--", label="true")
            angular.plot(t, np.degrees(values[:, 2]), label="measured")
            angular.plot(t, np.degrees(values[:, 4]), "--", label="true")
            linear.set_title(f"segment {segment.index} ({segment.kind}, {what}): {name}", fontsize=9)
            linear.set_ylabel("linear error (mm)")
            angular.set_ylabel("angular error (deg)")
            for axis in (linear, angular):
                axis.set_xlabel("time in segment (s)")
                axis.grid(True, alpha=0.3)
                axis.legend(fontsize=8)
        figure.tight_layout()
        files["vs_errors.png"] = _save(figure, directory / "vs_errors.png", write_atomically)
        plt.close(figure)
    if log.tracking_error:
        values = np.array(log.tracking_error)
        figure, axis = plt.subplots(figsize=(10, 3))
        axis.plot(values[:, 0] - values[0, 0], values[:, 1])
        for segment in log.segments:
            axis.axvline(segment.t_start - values[0, 0], color="grey", alpha=0.3)
        axis.set_xlabel("time (s)")
        axis.set_ylabel("max |q - q_plan| (rad or m)")
        axis.set_title("joint tracking error (grey: segment starts)")
        axis.grid(True, alpha=0.3)
        figure.tight_layout()
        files["tracking.png"] = _save(figure, directory / "tracking.png", write_atomically)
        plt.close(figure)
    return files


def _save(figure, path: Path, write_atomically) -> Path:
    import io

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=100)
    return write_atomically(path, buffer.getvalue())
