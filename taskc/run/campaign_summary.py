"""A campaign's summary: ``summary.json``, ``summary.md`` and two plots, from its results lines.

For each mode (``vs``: closed loop; ``no_vs``: the open-loop baseline), over the trials:

* ``success_rate`` k/n with its 95 % Wilson score interval: with p = k/n and z = 1.96,
  ``(p + z^2/2n ± z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)`` (it stays inside [0, 1] and is
  not empty at k = 0 or k = n, unlike the normal approximation);
* the final position error (m, the distance of the worst object's origin to its goal) and
  angle error (rad, the angle of ``R_goal^T R``): median and 95th percentile (linear
  interpolation) over the trials that have a finite final pose (a trial that could not be
  planned has none);
* failures by cause and by segment (``"3 put"``: the plan segment index and its kind;
  ``"end"``: the final placement check outside any segment).

Plots: ``errors.png`` (the distributions of the final errors, VS against no-VS) and
``success_vs_fault_size.png`` (success rate against the trial's fault size, see
:class:`taskc.run.fault_ranges.Draw`, in equal-count bins).
"""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path

import numpy as np

from taskc.artifacts import write_atomically

MODES = {"vs": "closed loop (VS)", "no_vs": "no VS (open loop)", "vs_recover": "closed loop + recovery"}


def modes_in(records: list[dict]) -> dict[str, str]:
    """The modes every record has (``vs_recover`` only in campaigns run with ``--recover``)."""
    return {mode: label for mode, label in MODES.items() if records and all(mode in r for r in records)}
Z_95 = 1.959963984540054


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (``(0, 1)`` without trials)."""
    if trials == 0:
        return 0.0, 1.0
    p = successes / trials
    denominator = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    low = 0.0 if successes == 0 else max(0.0, centre - half)  # exact ends, not 1e-17 off
    return low, 1.0 if successes == trials else min(1.0, centre + half)


def _quantiles(values: list[float]) -> tuple[float | None, float | None]:
    if not values:
        return None, None
    return float(np.median(values)), float(np.percentile(values, 95))


def _segment_order(item: tuple[str, int]) -> tuple[int, str]:
    """Failures by segment in plan order (``"2 lift"`` before ``"12 put"``), then end, plan."""
    where = item[0].split(" ", 1)[0]
    return (int(where), "") if where.isdigit() else (10**9, where)


def mode_summary(records: list[dict], mode: str) -> dict:
    """The figures of one mode over ``records`` (module docstring)."""
    outcomes = [r[mode] for r in records]
    successes = sum(o["success"] for o in outcomes)
    low, high = wilson_interval(successes, len(outcomes))
    positions = [o["position_error_m"] for o in outcomes if o["position_error_m"] is not None]
    angles = [o["angle_error_rad"] for o in outcomes if o["angle_error_rad"] is not None]
    p_median, p_95 = _quantiles(positions)
    a_median, a_95 = _quantiles(angles)
    failed = [o for o in outcomes if not o["success"]]
    by_segment = Counter("end" if o["segment"] is None and o["cause"] != "planning_failed"
                         else "plan" if o["segment"] is None else f"{o['segment']} {o['segment_kind']}"
                         for o in failed)
    return {
        "successes": successes,
        "success_rate": successes / len(outcomes) if outcomes else 0.0,
        "success_rate_ci95": [low, high],
        "position_error_median_m": p_median,
        "position_error_p95_m": p_95,
        "angle_error_median_rad": a_median,
        "angle_error_p95_rad": a_95,
        "failures": dict(sorted(Counter(o["cause"] for o in failed).items())),
        "failures_by_segment": dict(sorted(by_segment.items(), key=_segment_order)),
    }


def summarize(settings, records: dict[int, dict]) -> dict:
    """``summary.json``'s content."""
    ordered = [records[i] for i in sorted(records)]
    trial_s = [r["timing"]["total_s"] for r in ordered if "total_s" in r["timing"]]
    return {
        "format": "taskc-campaign-summary",
        "version": 1,
        "spec": settings.spec,
        "seed": settings.seed,
        "vision": settings.vision,
        "trials": len(ordered),
        "planned": sum(r["planned"] for r in ordered),
        **{mode: mode_summary(ordered, mode) for mode in modes_in(ordered) or ("vs", "no_vs")},
        "trial_wall_s_median": float(np.median(trial_s)) if trial_s else None,
    }


def _mm(value: float | None) -> str:
    return "—" if value is None else f"{value * 1e3:.2f} mm"


def _deg(value: float | None) -> str:
    return "—" if value is None else f"{math.degrees(value):.2f}°"


def _counts(counts: dict) -> str:
    return ", ".join(f"{key} {n}" for key, n in counts.items()) or "none"


def summary_markdown(summary: dict, ranges: dict) -> str:
    """``summary.md``: one table, VS and no-VS side by side, then the ranges drawn from."""
    rows = [
        ("success", lambda m: f"{m['successes']}/{summary['trials']} = {m['success_rate']:.1%} "
                              f"(95 % CI {m['success_rate_ci95'][0]:.1%}–{m['success_rate_ci95'][1]:.1%})"),
        ("position error median / p95",
         lambda m: f"{_mm(m['position_error_median_m'])} / {_mm(m['position_error_p95_m'])}"),
        ("angle error median / p95",
         lambda m: f"{_deg(m['angle_error_median_rad'])} / {_deg(m['angle_error_p95_rad'])}"),
        ("failures by cause", lambda m: _counts(m["failures"])),
        ("failures by segment", lambda m: _counts(m["failures_by_segment"])),
    ]
    lines = [f"# Campaign: `{Path(summary['spec']).name}`, {summary['trials']} trials", "",
             f"Seed {summary['seed']}, vision `{summary['vision']}`, {summary['planned']} of "
             f"{summary['trials']} trials planned.", ""]
    modes = {mode: label for mode, label in MODES.items() if mode in summary}
    lines += ["| | " + " | ".join(modes.values()) + " |", "|---|" + "---|" * len(modes)]
    lines += [f"| {name} | " + " | ".join(cell(summary[mode]) for mode in modes) + " |" for name, cell in rows]
    lines += ["", "Fault ranges (magnitudes; directions and signs drawn):", ""]
    lines += [f"- `{kind}`: " + ", ".join(f"{key} {bounds}" for key, bounds in fields.items())
              for kind, fields in ranges["ranges"].items() if fields is not None]
    lines += ["", "Plots: `errors.png`, `success_vs_fault_size.png`.", ""]
    return "\n".join(lines)


def _error_plot(records: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from taskc.run.runner import RunOptions

    tolerance = RunOptions()
    figure, axes = plt.subplots(1, 2, figsize=(10, 4))
    for axis, key, scale, unit, bound in (
            (axes[0], "position_error_m", 1e3, "mm", tolerance.position_tolerance_m),
            (axes[1], "angle_error_rad", 180 / math.pi, "deg", tolerance.angle_tolerance_rad)):
        axis.axvline(bound * scale, color="grey", linestyle="--", label="goal tolerance")
        for mode, label in modes_in(records).items():
            values = np.sort([r[mode][key] * scale for r in records if r[mode][key] is not None])
            if len(values):
                axis.step(np.maximum(values, 1e-4), np.arange(1, len(values) + 1) / len(values),
                          where="post", label=label)
        axis.set_xscale("log")
        axis.set_xlabel(f"final {key.split('_')[0]} error ({unit}, log)")
        axis.set_ylabel("fraction of trials at or below")
        axis.grid(True, alpha=0.3)
        axis.legend()
    figure.suptitle("Final error against the goal: distributions over the trials")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def _size_plot(records: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    planned = sorted((r for r in records if r["planned"]), key=lambda r: r["fault_size"])
    figure, axis = plt.subplots(figsize=(6, 4))
    bins = [b for b in np.array_split(np.arange(len(planned)), min(5, len(planned))) if len(b)]
    for mode, label in modes_in(planned).items():
        sizes = [np.mean([planned[i]["fault_size"] for i in b]) for b in bins]
        rates = [np.mean([planned[i][mode]["success"] for i in b]) for b in bins]
        axis.plot(sizes, rates, "o-", label=label)
    axis.set_xlabel("fault size (mean fraction of each range's high end)")
    axis.set_ylabel("success rate (equal-count bins)")
    axis.set_ylim(-0.05, 1.05)
    axis.grid(True, alpha=0.3)
    axis.legend()
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def write_summary(directory: Path, settings, records: dict[int, dict]) -> dict:
    """Write ``summary.json``, ``summary.md`` and the plots into ``directory``; the summary."""
    summary = summarize(settings, records)
    write_atomically(directory / "summary.json", json.dumps(summary, indent=2) + "\n")
    write_atomically(directory / "summary.md", summary_markdown(summary, settings.ranges))
    ordered = [records[i] for i in sorted(records)]
    if ordered:
        _error_plot(ordered, directory / "errors.png")
        _size_plot(ordered, directory / "success_vs_fault_size.png")
    return summary
