"""``taskc campaign SPEC --trials N -o DIR``: seeded fault trials, VS against no-VS, resumable."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from taskc.cli.app import app, console, err_console, guarded


def _print_summary(summary: dict, directory: Path) -> None:
    for mode, label in (("vs", "VS   "), ("no_vs", "no VS")):
        m = summary[mode]
        low, high = m["success_rate_ci95"]
        position = m["position_error_median_m"]
        angle = m["angle_error_median_rad"]
        errors = "" if position is None else f", median {position * 1e3:.2f} mm / {angle * 57.29578:.2f}°"
        console.print(f"  {label}: {m['successes']}/{summary['trials']} succeed "
                      f"(95 % CI {low:.0%}-{high:.0%}){errors}", highlight=False)
    console.print(f"wrote {directory / 'summary.md'}, {directory / 'summary.json'}, "
                  f"{directory / 'results.jsonl'}", highlight=False)


@app.command()
def campaign(
    spec: Annotated[Path, typer.Argument(help="The spec; every trial plans it with its own seed.")],
    trials: Annotated[int, typer.Option("--trials", min=1, help="Number of trials (0 .. N-1).")] = 10,
    faults: Annotated[Path | None, typer.Option(
        "--faults", help="Fault ranges file (schemas/taskc-fault-ranges.schema.json); default: "
                         "specs/faults/campaign_ranges.yaml's ranges.")] = None,
    executor: Annotated[str, typer.Option(help="`local`: a process pool on this machine; `ray`: Ray tasks."
                                          )] = "local",
    vision: Annotated[str, typer.Option(help="`render` or `oracle`, as for `taskc run`.")] = "render",
    seed: Annotated[int, typer.Option(help="Campaign seed: trial i plans and runs with seed + i and "
                                           "draws its faults from (seed, i).")] = 0,
    workers: Annotated[int | None, typer.Option(
        "--workers", min=1, help="Local executor: worker processes (default: every core).")] = None,
    ray_address: Annotated[str | None, typer.Option(
        "--ray-address", help="Ray executor: the cluster to join (`ray.init(address=...)`, e.g. "
                              "`auto` or `ray://head:10001`); default: a local Ray instance.")] = None,
    output: Annotated[Path, typer.Option("-o", "--output", help="Campaign directory (resumable).")] = Path(
        "campaign"),
    recover: Annotated[bool, typer.Option("--recover", help="Also run each draw closed loop with recovery "
                                                            "(`taskc run --recover`): a third column.")] = False,
) -> None:
    """Run N seeded trials of plan -> compile -> run, faults drawn from ranges, each with and without VS."""
    with guarded():
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        from taskc.run.campaign import campaign_settings, open_campaign, read_results, run_campaign
        from taskc.run.fault_ranges import load_ranges

        if vision not in ("render", "oracle"):
            raise typer.BadParameter("expected `render` or `oracle`", param_hint="--vision")
        if executor not in ("local", "ray"):
            raise typer.BadParameter("expected `local` or `ray`", param_hint="--executor")
        ranges = None if faults is None else load_ranges(faults)
        settings = campaign_settings(spec, ranges, seed, vision, recover=recover)
        open_campaign(output, settings)  # refuses another campaign's directory before anything runs
        done = len([i for i in read_results(output) if i < trials])
        if done:
            err_console.print(f"resuming {output}: {done} of {trials} trials already finished", highlight=False)
        columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                   TextColumn("ETA"), TimeRemainingColumn())
        with Progress(*columns, console=err_console) as bar:
            task = bar.add_task(f"campaign ({executor}, {workers or os.cpu_count()} workers)"
                                if executor == "local" else "campaign (ray)", total=trials, completed=done)

            def on_result(record: dict) -> None:
                bar.update(task, advance=1)

            result = run_campaign(output, settings, trials, executor, workers, ray_address, on_result)
        console.print(f"{result.ran} trials run, {result.skipped} already done", highlight=False)
        _print_summary(result.summary, output)
