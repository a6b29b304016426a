"""``taskc run BUNDLE_DIR --sim`` (and ``taskc run SPEC --sim``: plan, compile, then run)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from taskc.cli.app import app, console, err_console, guarded, print_json


def _bundle_from_spec(spec: Path, out: Path, seed: int) -> Path:
    """Plan and compile ``spec`` into ``out/plan.json`` and ``out/bundle`` (the shortcut form)."""
    from taskc.control import compile_bundle, write_bundle
    from taskc.errors import PlanningError
    from taskc.graph import build_graph
    from taskc.plan.artifact import write_plan
    from taskc.plan.planner import plan_world
    from taskc.world import build_world

    world = build_world(spec)
    graph = build_graph(world)
    plan_path = out / "plan.json"
    outcome = plan_world(world, graph, spec, plan_path, seed)
    if not outcome.success:
        raise PlanningError(f"{spec}: no plan ({outcome.result.message}); try `taskc plan {spec}` for the report")
    write_plan(plan_path, outcome.plan, outcome.timing)
    return write_bundle(compile_bundle(outcome.plan, graph, world=world), out / "bundle")


@app.command()
def run(
    source: Annotated[Path, typer.Argument(help="A bundle directory (`taskc compile`), or a spec file "
                                                "(planned and compiled first).")],
    sim: Annotated[bool, typer.Option("--sim", help="Run in simulation (PyBullet); the only backend today.")] = False,
    faults: Annotated[Path | None, typer.Option("--faults", help="Faults file (schemas/taskc-faults.schema.json)."
                                                )] = None,
    seed: Annotated[int, typer.Option(help="Seed of vision noise and dropout (and of planning for a spec).")] = 0,
    no_vs: Annotated[bool, typer.Option("--no-vs", help="Baseline: no vision at all; visual-servoing tasks run "
                                                        "on the model (open loop on objects).")] = False,
    vision: Annotated[str, typer.Option(help="`render`: cameras rendered and AprilTags detected; `oracle`: "
                                             "true tag poses with the same noise/latency/dropout, no rendering."
                                        )] = "render",
    grasp: Annotated[str, typer.Option(help="`friction`: the fingers hold the object; `fixed`: a fixed "
                                            "constraint attaches it when the gripper closes.")] = "friction",
    output: Annotated[Path, typer.Option("-o", "--output", help="Run directory (report, plots, HTML).")] = Path(
        "run"),
    physics_hz: Annotated[float, typer.Option("--physics-hz", help="Physics steps per second (a whole multiple of "
                                                                   "the bundle's control rate).")] = 1000.0,
    gui: Annotated[bool, typer.Option("--gui", help="Open PyBullet's window (needs a display).")] = False,
    meshcat: Annotated[bool, typer.Option("--meshcat", help="Stream the executed motion to a live meshcat "
                                                            "viewer (its URL is printed).")] = False,
    recover: Annotated[bool, typer.Option("--recover", help="After a recoverable failure (object dropped, "
                                                            "grasp lost, error beyond bound) replan from "
                                                            "the estimated state and go on (also "
                                                            "controller.recovery in the spec).")] = False,
    json_output: Annotated[bool, typer.Option("--json", help="Print the report as JSON.")] = False,
) -> None:
    """Execute a controller bundle in simulation under the supervisor; write report, plots and HTML."""
    with guarded(json_output):
        from taskc.errors import TaskcError
        from taskc.run.runner import RunOptions, run_bundle

        if not sim:
            raise TaskcError("taskc run executes in simulation only for now: add `--sim`")
        if vision not in ("render", "oracle"):
            raise typer.BadParameter("expected `render` or `oracle`", param_hint="--vision")
        if grasp not in ("friction", "fixed"):
            raise typer.BadParameter("expected `friction` or `fixed`", param_hint="--grasp")
        bundle = source
        if source.is_file():
            bundle = _bundle_from_spec(source, output, seed)
        from taskc.run.legged import is_legged_bundle, run_legged_command

        if is_legged_bundle(bundle):  # a robot on its feet: the legged runtime (docs/humanoid.md)
            raise typer.Exit(run_legged_command(bundle, output, no_vs, console, faults=faults, gui=gui,
                                                meshcat=meshcat, recover=recover, json=json_output))
        options = RunOptions(seed=seed, vision=vision, no_vs=no_vs, grasp_mode=grasp, gui=gui, meshcat=meshcat,
                             physics_hz=physics_hz, faults_file=faults, recover=True if recover else None)

        def on_viewer(url: str) -> None:
            err_console.print(f"live viewer at {url}", highlight=False)

        if json_output:
            result = run_bundle(bundle, options, output, on_viewer=on_viewer)
            print_json(result.report.model_dump(mode="json"))
            raise typer.Exit(0 if result.report.success else 1)
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                      TimeElapsedColumn(), console=err_console, transient=True) as bar:
            task = bar.add_task("running", total=None)

            def progress(index, segment):
                bar.update(task, total=index + 1 if bar.tasks[0].total is None else bar.tasks[0].total,
                           completed=index, description=f"segment {index} {segment.kind}: {segment.transition}")

            result = run_bundle(bundle, options, output, progress, on_viewer)
        report = result.report
        for s in report.segments:
            error = "" if s.task_error is None else (f", task error {s.task_error.position_m * 1e3:.2f} mm / "
                                                     f"{s.task_error.angle_rad * 57.29578:.2f}°")
            console.print(f"  {'ok  ' if s.ok else 'FAIL'} {s.kind:8s} {s.duration_s:6.2f} s "
                          f"{'VS ' if s.visual_servoing else '   '}{s.transition}{error}", highlight=False)
        for o in report.objects:
            if o.position_error_m is not None:
                console.print(f"  {o.name}: {o.position_error_m * 1e3:.2f} mm, {o.angle_error_rad * 57.29578:.2f}° "
                              "from its goal", highlight=False)
        for a in report.attempts or []:
            planning = "" if a.planning_time_s is None else f", replanned in {a.planning_time_s:.2f} s"
            console.print(f"  recovery {a.index} after {a.cause.value} (segment {a.failed_segment}): "
                          f"state {a.estimated_state}{planning}: {a.outcome}", highlight=False)
        if report.failure is not None:
            console.print(f"[bold red]failed[/] ({report.failure.cause.value}): {report.failure.message}",
                          highlight=False)
        else:
            console.print("[bold green]success[/]")
        console.print(f"wrote {', '.join(str(p) for p in result.files.values())}", highlight=False)
        console.print(f"tick p50 {report.timing.tick_p50_s * 1e3:.2f} ms, p95 {report.timing.tick_p95_s * 1e3:.2f} "
                      f"ms; {report.timing.real_time_factor:.1f}x real time", highlight=False)
        if not report.success:
            raise typer.Exit(1)
