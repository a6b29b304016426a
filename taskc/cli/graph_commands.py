"""``taskc graph SPEC -o DIR [--json]``: build the constraint graph, write graph.json, DOT, SVG, print a summary."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from taskc.artifacts import write_atomically
from taskc.cli.app import app, console, guarded, print_json


@app.command("graph")
def graph_command(
    spec: Annotated[Path, typer.Argument(help="Spec file (YAML).")],
    out: Annotated[Path, typer.Option("-o", "--out", help="Output directory.")] = Path("out/graph"),
    json_output: Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout (for scripts).")] = False,
    no_prune: Annotated[bool, typer.Option("--no-prune", help="Keep every state (no sampling).")] = False,
    tries: Annotated[int | None, typer.Option("--tries", help="Pruning tries per state (default: spec "
                                                              "planner.pruning_tries).")] = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the pruning samples.")] = 0,
    image: Annotated[str, typer.Option("--image", help="Diagram format: svg, png or none.")] = "svg",
):
    """Build the manipulation constraint graph of SPEC (states, waypoints, transitions, pruning)."""
    with guarded(json_output):
        from taskc.graph import build_graph
        from taskc.graph.diagram import draw, to_dot
        from taskc.graph.reachability import check_reachability
        from taskc.world import build_world

        world = build_world(spec)
        graph = build_graph(world, prune=not no_prune, rng_seed=seed, tries=tries)
        check_reachability(graph)  # a goal no gripper can grasp: an error naming it, before anything is written
        # Each file is whole or absent (old content kept) if taskc stops while writing.
        write_atomically(out / "graph.json", json.dumps(graph.to_json(), indent=2) + "\n")
        write_atomically(out / "graph.dot", to_dot(graph))
        files = [str(out / "graph.json"), str(out / "graph.dot")]
        if image != "none":
            files.append(str(draw(graph, out / f"graph.{image}")))
        if json_output:
            summary = graph.summary_json()
            summary["files"] = files
            print_json(summary)
            return
        _print_summary(graph, files)


def _print_summary(graph, files) -> None:
    states = Table(title=f"{graph.world.spec.name}: {len(graph.states)} states", show_lines=False)
    for column in ("state", "kind", "grasps", "constraints", "tries"):
        states.add_column(column)
    for s in graph.states.values():
        mark = " (initial)" if s.name == graph.initial_state else (" (goal)" if s.name in graph.goal_states else "")
        states.add_row(s.name + mark, s.kind, str(len(s.grasps)), ", ".join(c.name for c in s.constraints),
                       str(graph.tries.get(s.name, "-")))
    console.print(states)
    counts = graph.counts()
    kinds = Table(title=f"{len(graph.transitions)} transitions by kind")
    kinds.add_column("kind")
    kinds.add_column("count", justify="right")
    kinds.add_column("examples")
    for kind, count in counts["transitions"].items():
        examples = [t.name for t in graph.transitions.values() if t.kind == kind][:3]
        kinds.add_row(kind, str(count), "; ".join(examples))
    console.print(kinds)
    if graph.pruned:
        pruned = Table(title=f"{len(graph.pruned)} pruned states")
        for column in ("state", "reason", "detail"):
            pruned.add_column(column)
        for p in graph.pruned:
            pruned.add_row(p.name, p.reason, p.detail)
        console.print(pruned)
    else:
        console.print("no state pruned")
    console.print(f"hash {graph.hash}; build {graph.timings.get('build', 0) * 1e3:.1f} ms, "
                  f"prune {graph.timings.get('prune', 0) * 1e3:.1f} ms")
    for f in files:
        console.print(f"wrote {f}")
