"""The main job on one spec, end to end, as a user would run it: ``python -m taskc.demo SPEC --out DIR``.

It runs the real command line, one stage after the other (validate, inspect,
view, graph, plan, check, view the plan, compile, inspect the bundle, then run the
bundle in simulation: nominal, with the object away from where the spec says, and
that again without visual servoing as the baseline), each with ``--json``, and
writes ``DIR/report.md`` with each stage's outcome, its key figures and the files it
wrote. A stage that fails stops the chain (except the baseline, whose failure is the
point); the report says which and why, and the exit code is 1. ``make demo`` runs it
on the built-in Panda example.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from rich.console import Console
from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

console = Console(stderr=True)


@dataclass
class Stage:
    """One command of the chain, what it writes, and how to summarize its JSON output."""

    title: str
    arguments: list[str]
    outputs: list[str] = field(default_factory=list)
    json_output: bool = True
    may_fail: bool = False  # a baseline expected to fail: its failure is reported, the chain goes on
    result: dict | None = None
    seconds: float = 0.0
    error: str | None = None


def stages(spec: Path, out: Path, seed: int, faults: Path | None = None) -> list[Stage]:
    plan = out / "plan.json"
    bundle = str(out / "bundle")

    def run(title: str, name: str, extra: list[str], may_fail: bool = False) -> Stage:
        directory = out / name
        return Stage(title, ["run", bundle, "--sim", "--seed", str(seed), "-o", str(directory), *extra],
                     [str(directory / f) for f in ("report.md", "vs_errors.png", "tracking.png", "run.html")],
                     may_fail=may_fail)

    runs = [run("Run in simulation (rendered vision)", "run", [])]
    if faults is not None:
        runs += [run("Run with the object off its spec pose (visual servoing)", "run_pose_error",
                     ["--faults", str(faults)]),
                 run("Same, without visual servoing (baseline)", "run_pose_error_no_vs",
                     ["--faults", str(faults), "--no-vs"], may_fail=True)]
    return [
        Stage("Validate the spec", ["validate", str(spec)]),
        Stage("Describe the world model", ["inspect", str(spec)]),
        Stage("Scene at the initial configuration", ["view", str(spec), "--html", str(out / "scene.html"),
                                                       "--geometry", "collision"], [str(out / "scene.html")],
              json_output=False),
        Stage("Build the constraint graph", ["graph", str(spec), "-o", str(out / "graph")],
              [str(out / "graph" / "graph.json"), str(out / "graph" / "graph.svg")]),
        Stage("Plan a manipulation path", ["plan", str(spec), "-o", str(plan), "--seed", str(seed)], [str(plan)]),
        Stage("Check the plan independently", ["check", str(plan)]),
        Stage("Animate the plan", ["view", str(plan), "--html", str(out / "plan.html"), "--geometry", "collision"],
              [str(out / "plan.html")], json_output=False),
        Stage("Compile the controller bundle", ["compile", str(plan), "-o", str(out / "bundle")],
              [str(out / "bundle" / "manifest.json")]),
        Stage("Describe the bundle", ["inspect", str(out / "bundle")]),
        *runs,
    ]


def run_stage(stage: Stage) -> None:
    command = [sys.executable, "-m", "taskc", *stage.arguments, *(["--json"] if stage.json_output else [])]
    start = time.perf_counter()
    completed = subprocess.run(command, check=False, capture_output=True, text=True,
                               env={**os.environ, "COLUMNS": "120"})
    stage.seconds = time.perf_counter() - start
    if stage.json_output and completed.stdout.strip():
        try:
            stage.result = json.loads(completed.stdout)
        except ValueError:
            stage.result = None
    if completed.returncode != 0:
        message = (completed.stderr.strip() or completed.stdout.strip()).splitlines()
        stage.error = "\n".join(message[-15:]) or f"exit code {completed.returncode}"


def key_figures(stage: Stage) -> str:
    """The few numbers of a stage's JSON output a person looks for first."""
    result = stage.result
    if not isinstance(result, dict):
        return ""
    wanted = ["ok", "nq", "nv", "active_dof", "success", "plan_time_s", "graph_time_s", "optimize_time_s",
              "duration_s", "compile_time_s"]
    parts = [f"{key} = {_short(result[key])}" for key in wanted if key in result]
    for key in ("states", "transitions", "segments", "violations", "pruned"):
        if isinstance(result.get(key), list):
            parts.append(f"{len(result[key])} {key}")
    for entry in result.get("objects", []) if isinstance(result.get("objects"), list) else []:
        if isinstance(entry, dict) and entry.get("position_error_m") is not None:
            parts.append(f"{entry.get('name')} {entry['position_error_m'] * 1e3:.2f} mm / "
                         f"{entry.get('angle_error_rad', 0.0) * 57.29578:.2f}° from its goal")
    failure = result.get("failure")
    if isinstance(failure, dict):
        parts.append(f"failure: {failure.get('cause')}")
    files = result.get("files")
    if isinstance(files, list) and all(isinstance(f, dict) for f in files):
        parts.append(f"{sum(not f.get('ok', True) for f in files)} invalid files")
    return ", ".join(parts)


def _short(value) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _cell(text) -> str:
    """Text safe inside a markdown table cell (transition names contain `|`)."""
    return str(text).replace("|", "\\|")


def segments_table(stage: Stage) -> list[str]:
    """Markdown rows of a plan's or a bundle's segments (bundles also say what each stack holds)."""
    segments = (stage.result or {}).get("segments")
    if not isinstance(segments, list) or not segments:
        return []
    bundle = any("tasks" in segment for segment in segments)
    header = "| # | transition | kind | duration (s) |" + (" visual servoing | tasks (level) |" if bundle else "")
    lines = ["", header, "|---|---|---|---|" + ("---|---|" if bundle else "")]
    for index, segment in enumerate(segments):
        duration = segment.get("duration_s")
        row = (f"| {index} | `{_cell(segment.get('transition'))}` | {segment.get('kind')} | "
               f"{duration:.3f} |" if isinstance(duration, (int, float)) else "")
        if bundle:
            servo = segment.get("visual_servoing") or {}
            tasks = ", ".join(f"{t.get('type')} ({t.get('level')})" for t in segment.get("tasks", []))
            row += f" {'yes' if servo.get('used') else 'no'}: {_cell(servo.get('reason', ''))} | {tasks} |"
        lines.append(row)
    return lines


def write_report(spec: Path, out: Path, chain: list[Stage]) -> Path:
    lines = [f"# taskc demo: `{spec.name}`", "",
             "Each stage below is a real `taskc` command; rerun any of them by hand.", "",
             "| stage | command | status | time (s) | figures |", "|---|---|---|---|---|"]
    for stage in chain:
        status = "not run" if stage.seconds == 0 and stage.error is None else (
            ("failed (baseline)" if stage.may_fail else "FAILED") if stage.error else "ok")
        lines.append(f"| {stage.title} | `taskc {_cell(' '.join(stage.arguments))}` | {status} | "
                     f"{stage.seconds:.2f} | {key_figures(stage)} |")
    for stage in chain:
        if stage.error and not stage.may_fail:
            lines += ["", f"## {stage.title} failed", "", "```", stage.error, "```"]
        if stage.title.startswith("Plan") or stage.title.startswith("Describe the bundle"):
            table = segments_table(stage)
            if table:
                lines += ["", f"## {stage.title}: segments", *table]
    runs = [stage for stage in chain if stage.arguments[0] == "run" and isinstance(stage.result, dict)]
    if runs:
        lines += ["", "## Runs in simulation", "", "| run | success | final object error | failure |",
                  "|---|---|---|---|"]
        for stage in runs:
            failure = stage.result.get("failure") or {}
            errors = "; ".join(f"{o['name']} {o['position_error_m'] * 1e3:.2f} mm / "
                               f"{o['angle_error_rad'] * 57.29578:.2f}°" for o in stage.result.get("objects", [])
                               if o.get("position_error_m") is not None)
            lines.append(f"| {stage.title} | {stage.result.get('success')} | {errors} | "
                         f"{_cell(failure.get('message', '-'))} |")
    written = [p for stage in chain if (not stage.error or stage.may_fail) and stage.seconds
               for p in stage.outputs if Path(p).exists()]
    lines += ["", "## Files", ""] + [f"- `{p}`" for p in written]
    report = out / "report.md"
    tmp = report.with_suffix(".md.tmp")
    tmp.write_text("\n".join(lines) + "\n")
    os.replace(tmp, report)
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec", type=Path)
    parser.add_argument("--out", type=Path, default=Path("out/demo"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--faults", type=Path, default=None,
                        help="A faults file for the model-error runs (default: none for other specs; the "
                             "cube pose error for the built-in example)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    faults = args.faults
    if faults is None and args.spec.name == "panda_pick_place.yaml":
        from taskc.data import specs_dir

        faults = specs_dir() / "faults" / "cube_pose_error.yaml"
    chain = stages(args.spec, args.out, args.seed, faults)
    failed = False
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(), console=console) as bar:
        task = bar.add_task("demo", total=len(chain))
        for stage in chain:
            bar.update(task, description=stage.title)
            run_stage(stage)
            bar.advance(task)
            if stage.error and not stage.may_fail:
                failed = True
                break
    report = write_report(args.spec, args.out, chain)
    for stage in chain:
        mark = ("[yellow]failed, as a baseline may[/]" if stage.may_fail else "[red]FAILED[/]") if stage.error \
            else ("[green]ok[/]" if stage.seconds else "[dim]not run[/]")
        console.print(f"{mark} {stage.title} ({stage.seconds:.1f} s) {key_figures(stage)}")
        if stage.error:
            console.print(stage.error, markup=False)
    console.print(f"report: {report}; scene and plan animations: {args.out / 'scene.html'}, "
                  f"{args.out / 'plan.html'}; executed runs: {args.out}/run*/report.md, vs_errors.png, "
                  "run.html (open the HTML in a browser)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
