"""``taskc plan``, ``taskc check``, ``taskc bench`` (and the plan branch of ``taskc view``)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from taskc.cli.app import app, console, err_console, guarded, print_json


@app.command()
def plan(
    spec: Annotated[Path, typer.Argument(help="The spec file.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Plan file to write.")] = Path("plan.json"),
    seed: Annotated[int | None, typer.Option(help="Random seed (default: planner.seed of the spec).")] = None,
    timeout: Annotated[float | None, typer.Option(
        help="Search timeout in seconds (default: planner.timeout_s, none with --max-iterations).")] = None,
    max_iterations: Annotated[int | None, typer.Option(
        "--max-iterations", min=1, help="Iteration budget instead of the timeout: the same seed and budget "
        "give the same plan on any machine (default: planner.max_iterations, under the timeout).")] = None,
    json_output: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
):
    """Plan a manipulation path (Manipulation RRT, shortcut, timing) and write the plan file."""
    from taskc.errors import PlanningError
    from taskc.plan.artifact import write_plan
    from taskc.plan.planner import plan_spec, summary

    with guarded(json_output):
        if json_output:
            outcome = plan_spec(spec, output, seed, timeout, max_iterations=max_iterations)
        else:
            from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

            with Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(),
                          console=err_console, transient=True) as bar:
                task = bar.add_task("planning", total=None)

                def progress(stats):
                    bar.update(task, description=f"planning: {stats.iterations} iterations, {stats.nodes} nodes")

                outcome = plan_spec(spec, output, seed, timeout, progress, max_iterations)
        result = summary(outcome)
        if outcome.success:
            write_plan(output, outcome.plan, outcome.timing)
            result["plan"] = str(output)
        if json_output:
            print_json(result)
            if not outcome.success:
                raise typer.Exit(1)
            return
        if not outcome.success:
            report = outcome.result.stats.report(list(outcome.planner.graph.states))
            trees = "\n".join(
                f"tree {t['tree']} (from the {t['from']}): {_count(t['nodes'], 'node')} in "
                f"{_count(len(t['states']), 'state')}"
                + (f"\n  {t['hint']}" if "hint" in t else "") for t in outcome.planner.tree_report())
            apart = result["leaves_never_joined"]
            if apart:
                trees += "\nstates reached by several trees on leaves never joined (placements differ):\n" + \
                    "\n".join(f"  `{a['state']}`: " + ", ".join(f"tree {t} on {n} {'leaf' if n == 1 else 'leaves'}"
                                                             for t, n in a["leaves_per_tree"].items())
                               for a in apart[:10])
            raise PlanningError(f"{outcome.result.message}\n{report}\n{trees}")
        console.print(f"wrote {output}: {len(result['segments'])} segments, "
                      f"{outcome.metrics['duration_s']:.2f} s of motion")
        for s in result["segments"]:
            console.print(f"  {s['kind']:8s} {s['duration_s']:6.2f} s  {s['transition']}", highlight=False)
        console.print(f"search {result['plan_time_s'] * 1e3:.0f} ms ({result['iterations']} iterations, "
                      f"{result['nodes']} nodes, {result['collision_checks']} collision checks), "
                      f"graph {result['graph_time_s'] * 1e3:.0f} ms, shortcut+timing "
                      f"{result['optimize_time_s'] * 1e3:.0f} ms; arm path "
                      f"{outcome.metrics['arm_path_length_rad']:.2f} rad",
                      highlight=False)


@app.command()
def check(
    plan_file: Annotated[Path, typer.Argument(help="A plan file written by `taskc plan`.")],
    fine_step: Annotated[float | None, typer.Option(
        help="Collision resolution (default: validation_step / 2).")] = None,
    json_output: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
):
    """Re-validate a plan: collisions at fine resolution, constraints, leaves, limits. Exit 1 on violations."""
    from taskc.plan.check import check_plan

    with guarded(json_output):
        if json_output:
            violations, info = check_plan(plan_file, fine_step)
        else:
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                          TextColumn("samples"), TimeElapsedColumn(), TimeRemainingColumn(),
                          console=err_console, transient=True) as bar:
                task = bar.add_task("building the world and graph from the spec", total=None)

                def progress(done, total, segment):
                    bar.update(task, completed=done, total=total,
                               description=f"checking: segment {segment.index + 1} "
                                           f"({segment.kind}) done")

                violations, info = check_plan(plan_file, fine_step, progress)
        if json_output:
            print_json({"ok": not violations, "violations": [v.to_json() for v in violations], **info})
        elif violations:
            err_console.print(f"[bold red]{len(violations)} violation(s)[/] (first ones):")
            for v in violations[:20]:
                err_console.print("  " + v.format(), highlight=False, markup=False)
        else:
            console.print(f"ok: {info['segments']} segments, {info['samples']} samples, "
                          f"{info['collision_checks']} collision checks at {info['fine_step']:g} "
                          f"({info['pair_bounds']} pair bounds over {info['pairs']} pairs)",
                          highlight=False)
        if violations:
            raise typer.Exit(1)


@app.command()
def bench(
    spec: Annotated[Path, typer.Argument(help="The spec file.")],
    runs: Annotated[int, typer.Option(help="Number of seeds (0..runs-1).")] = 20,
    first_seed: Annotated[int, typer.Option(help="First seed.")] = 0,
    timeout: Annotated[float | None, typer.Option(help="Per-run search timeout (s).")] = None,
    json_output: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
):
    """Plan a spec for many seeds: success rate, median / p90 plan time, nodes, time shares."""
    from taskc.plan.bench import bench_spec

    with guarded(json_output):
        def progress(run):
            if not json_output:
                err_console.print(f"  seed {run['seed']}: {'ok' if run['success'] else 'FAILED'} "
                                  f"{run['plan_time_s'] * 1e3:.0f} ms", highlight=False)

        out = bench_spec(spec, runs, first_seed, timeout, progress)
        if json_output:
            print_json(out)
            return
        if out["median_time_s"] is None:
            console.print(f"{out['runs']} runs: none succeeded; time in projection {out['share_projection']:.0%}, "
                          f"collision checking {out['share_collision']:.0%} (`taskc plan` on one seed reports "
                          "why)", highlight=False)
            return
        console.print(
            f"{out['runs']} runs: success {out['success_rate']:.0%}, median {out['median_time_s'] * 1e3:.0f} ms, "
            f"p90 {out['p90_time_s'] * 1e3:.0f} ms, median nodes {out['median_nodes']:.0f}, "
            f"median collision checks {out['median_collision_checks']:.0f}; time in projection "
            f"{out['share_projection']:.0%}, collision checking {out['share_collision']:.0%}", highlight=False)


def view_plan(path: Path, html: Path | None, geometry: str = "visual", open_viewer: bool = False) -> None:
    """Animation of a plan file (called by ``taskc view PLAN.json``)."""
    from taskc.plan.artifact import read_plan, resolve_spec
    from taskc.world import build_world

    plan = read_plan(path)
    world = build_world(resolve_spec(plan, path))
    times, qs = plan.samples()
    if html is not None:
        from taskc.world.viewer import animation_html

        written = animation_html(world, times, qs, html, geometry)
        console.print(f"wrote {written} ({written.stat().st_size / 1e6:.1f} MB): open it in a browser")
    if open_viewer:
        from taskc.cli.world_commands import serve_live

        serve_live(world, list(qs), geometry)


def _count(number: int, noun: str) -> str:
    return f"{number} {noun}{'' if number == 1 else 's'}"
