"""Commands on controller bundles: ``taskc compile PLAN -o BUNDLE_DIR``; ``taskc inspect BUNDLE_DIR``.

``taskc inspect`` is shared with the world commands: it calls :func:`inspect_bundle`
when its argument is a directory.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from taskc.cli.app import app, console, guarded, print_json


def bundle_summary(bundle) -> dict:
    """What ``taskc inspect BUNDLE --json`` prints: per segment, transition, kind, duration, VS, tasks."""
    manifest = bundle.manifest
    segments = []
    for segment in manifest.segments:
        segments.append({
            "index": segment.index,
            "transition": segment.transition,
            "kind": segment.kind,
            "duration_s": segment.duration_s,
            "visual_servoing": {"used": segment.visual_servoing.used, "reason": segment.visual_servoing.reason},
            "tasks": [{"name": t.name, "type": t.type, "level": t.level, "priority": t.priority,
                       "weight": t.weight, "gain": t.gain, "measured_inputs": t.measured_inputs,
                       **({"measurement": t.measurement} if hasattr(t, "measurement") else {})}
                      for t in segment.tasks],
            "omitted_tasks": [o.model_dump() for o in segment.omitted_tasks],
            "gripper_actions": segment.gripper_actions.model_dump(),
        })
    return {"ok": True, "bundle": str(bundle.path), "format": manifest.format, "version": manifest.version,
            "spec": manifest.spec.model_dump(), "rate_hz": manifest.control.rate_hz,
            "duration_s": manifest.duration_s, "segments": segments}


def inspect_bundle(path: Path, json_output: bool = False) -> None:
    """Print a bundle's segments: transition, kind, duration, and the stack (tasks, level, weight, gain, inputs)."""
    from taskc.control.bundle import load_bundle

    with guarded(json_output):
        summary = bundle_summary(load_bundle(path))
        if json_output:
            print_json(summary)
            return
        console.print(f"[bold]bundle[/] {summary['bundle']} (format {summary['format']} v{summary['version']}), "
                      f"spec {summary['spec']['name']}, {len(summary['segments'])} segments, "
                      f"{summary['duration_s']:.2f} s at {summary['rate_hz']:g} Hz")
        for seg in summary["segments"]:
            vs = seg["visual_servoing"]
            console.print(f"\n[bold]{seg['index']}[/] {seg['transition']}  [cyan]{seg['kind']}[/]  "
                          f"{seg['duration_s']:.2f} s  visual servoing: {'yes' if vs['used'] else 'no'} "
                          f"({vs['reason']})", highlight=False, soft_wrap=True)
            table = Table("task", "level", "priority", "weight", "gain", "measured inputs", show_edge=False)
            for task in seg["tasks"]:
                table.add_row(task["name"], str(task["level"]), task["priority"], f"{task['weight']:g}",
                              "-" if task["gain"] is None else f"{task['gain']:g}/s",
                              ", ".join(task["measured_inputs"]) or "-")
            console.print(table)
            for omitted in seg["omitted_tasks"]:
                console.print(f"  omitted {omitted['name']}: {omitted['reason']}", highlight=False)
            for when in ("at_start", "at_end"):
                for action in seg["gripper_actions"][when]:
                    console.print(f"  {when.replace('_', ' ')}: {action['command']} {action['gripper']} "
                                  f"{action['joints']}", highlight=False)


@app.command("compile")
def compile_command(
    plan: Annotated[Path, typer.Argument(help="A plan file (taskc-plan v1) from `taskc plan`.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Bundle directory to write (replaced atomically).")],
    templates: Annotated[Path | None, typer.Option(
        "--templates", help="Template directory overriding the built-in ones (kinds it lacks stay built-in).")] = None,
    replay: Annotated[bool, typer.Option("--replay", help="Replay the bundle open loop in PlaCo and report the "
                                                          "error against the plan.")] = False,
    json_output: Annotated[bool, typer.Option("--json", help="Print a JSON summary.")] = False,
) -> None:
    """Compile a plan into a controller bundle: one PlaCo task stack per segment (paper IV-B)."""
    with guarded(json_output):
        from taskc.control import compile_bundle, load_bundle, write_bundle
        from taskc.graph import build_graph
        from taskc.plan.artifact import read_plan, resolve_spec
        from taskc.world import build_world

        data = read_plan(plan)
        world = build_world(resolve_spec(data, plan))
        graph = build_graph(world)  # as the planner builds it: the plan's graph hash must match
        bundle = compile_bundle(data, graph, templates, world=world)
        directory = write_bundle(bundle, output)
        result = {"ok": True, "bundle": str(directory), "segments": len(bundle.segments),
                  "compile_time_s": round(bundle.compile_time_s, 4),
                  "visual_servoing_segments": [s.index for s in bundle.segments if s.visual_servoing.used]}
        if replay:
            from taskc.run.replay import replay_bundle

            report = replay_bundle(load_bundle(directory), world)
            result["replay"] = {"max_position_error_m": report.max_position_error,
                                "position_error_m": report.position_error,
                                "orientation_error_rad": report.orientation_error, "time_s": report.time_s}
        if json_output:
            print_json(result)
            return
        console.print(f"wrote {directory}: {result['segments']} segments in {result['compile_time_s']:.3f} s; "
                      f"visual servoing on segments {result['visual_servoing_segments'] or 'none'}", highlight=False)
        if replay:
            for frame, error in result["replay"]["position_error_m"].items():
                console.print(f"  replay {frame}: max {error * 1e3:.4f} mm", highlight=False)
