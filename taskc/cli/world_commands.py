"""Commands on the world model: ``taskc inspect``, ``taskc view``.

Both accept several kinds of artifact and dispatch on what they are given:
``inspect SPEC`` describes the world, ``inspect BUNDLE_DIR`` a controller bundle;
``view SPEC`` shows the initial scene, ``view PLAN.json`` animates a plan.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from taskc.cli.app import app, console, guarded, print_json
from taskc.errors import ArtifactError
from taskc.world import World, build_world


def describe_world(world: World) -> dict:
    """A JSON-ready description of the world: DoF, joints, grippers, handles, surfaces, pairs."""
    model = world.model
    joints = []
    for j in range(1, model.njoints):
        start, count = model.idx_qs[j], model.nqs[j]
        joints.append({
            "name": model.names[j],
            "type": model.joints[j].shortname().replace("JointModel", ""),
            "nq": int(count),
            "lower": [float(x) for x in model.lowerPositionLimit[start:start + count]] if count == 1 else None,
            "upper": [float(x) for x in model.upperPositionLimit[start:start + count]] if count == 1 else None,
            "locked": start in world.locked_q,
        })
    geometries = world.collision_model.geometryObjects
    return {
        "name": world.spec.name,
        "nq": int(model.nq),
        "nv": int(model.nv),
        "active_dof": int(world.active_v.sum()),
        "joints": joints,
        "grippers": [{"name": g.name, "clearance": g.clearance,
                      "bodies": [geometries[i].name for i in g.body_geometries]} for g in world.grippers.values()],
        "handles": [{"name": h.name, "clearance": h.clearance, "approach_axis": h.approach_axis.tolist(),
                     "mask": list(h.mask)} for h in world.handles.values()],
        "objects": [{"name": o.name, "geometries": [geometries[i].name for i in o.geometries],
                     "surfaces": list(o.surfaces)} for o in world.objects.values()],
        "surfaces": [{"name": s.name, "owner": s.owner, "vertices": len(s.vertices_2d)}
                     for s in world.surfaces.values()],
        "geometries": len(geometries),
        "collision_pairs": {**world.pair_report,
                            "pairs": [[geometries[p.first].name, geometries[p.second].name]
                                      for p in world.collision_model.collisionPairs]},
    }


def _print_world(description: dict, build_time: float) -> None:
    console.print(f"[bold]{description['name']}[/]: nq {description['nq']}, nv {description['nv']}, "
                  f"{description['active_dof']} active DoF (built in {build_time:.2f} s)")
    joints = Table("joint", "type", "limits", "locked", title="Joints")
    for joint in description["joints"]:
        limits = f"[{joint['lower'][0]:.4g}, {joint['upper'][0]:.4g}]" if joint["lower"] else "-"
        joints.add_row(joint["name"], joint["type"], limits, "yes" if joint["locked"] else "")
    console.print(joints)
    grippers = Table("gripper", "clearance", "own bodies", title="Grippers")
    for gripper in description["grippers"]:
        grippers.add_row(gripper["name"], f"{gripper['clearance']:.3g}", ", ".join(gripper["bodies"]))
    console.print(grippers)
    handles = Table("handle", "clearance", "approach axis", "mask", title="Handles")
    for handle in description["handles"]:
        mask = "".join("1" if m else "0" for m in handle["mask"])
        handles.add_row(handle["name"], f"{handle['clearance']:.3g}", str(handle["approach_axis"]), mask)
    console.print(handles)
    surfaces = Table("surface", "owner", "vertices", title="Contact surfaces")
    for surface in description["surfaces"]:
        surfaces.add_row(surface["name"], surface["owner"] or "environment", str(surface["vertices"]))
    console.print(surfaces)
    pairs = description["collision_pairs"]
    console.print(f"Collision pairs: {pairs['kept']} kept of {pairs['candidates']} candidates "
                  f"({pairs['srdf']} disabled by SRDF, {pairs['never_or_always_colliding']} never/always "
                  f"colliding in sampling); {description['geometries']} geometries")


_ARTIFACT_HINTS = {
    "taskc-plan": "a plan: check it with `taskc check`, animate it with `taskc view PLAN --html FILE`, "
                  "or compile it and inspect the bundle",
    "taskc-graph": "a constraint graph: `taskc graph SPEC` prints its summary",
    "taskc-bundle": "a bundle manifest: inspect its directory instead",
}


def _refuse_artifact(path: Path) -> None:
    """A JSON artifact given where a spec is expected: say what it is instead of listing spec errors."""
    if path.suffix != ".json" or not path.is_file():
        return
    import json

    try:
        head = json.loads(path.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError):
        return
    kind = head.get("format") if isinstance(head, dict) else None
    if kind in _ARTIFACT_HINTS:
        raise ArtifactError(f"{path} is {_ARTIFACT_HINTS[kind]}; `taskc inspect` takes a spec file or a "
                            "bundle directory")


@app.command()
def inspect(
    path: Annotated[Path, typer.Argument(help="A spec file (world summary) or a bundle directory.")],
    json_output: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    pairs: Annotated[bool, typer.Option("--pairs", help="List every kept collision pair.")] = False,
):
    """Describe a spec's world model (DoF, joints, grippers, handles, surfaces, collision pairs) or a bundle."""
    with guarded(json_output):
        if path.is_dir():
            from taskc.cli.compile_commands import inspect_bundle

            inspect_bundle(path, json_output)
            return
        _refuse_artifact(path)
        start = time.perf_counter()
        world = build_world(path)
        description = describe_world(world)
        if json_output:
            print_json(description)
            return
        _print_world(description, time.perf_counter() - start)
        if pairs:
            for first, second in description["collision_pairs"]["pairs"]:
                console.print(f"  {first} -- {second}")


@app.command()
def view(
    path: Annotated[Path, typer.Argument(help="A spec file (initial scene) or a plan file (.json, animation).")],
    html: Annotated[Path | None, typer.Option("--html", help="Write a standalone HTML page here.")] = None,
    open_viewer: Annotated[bool, typer.Option("--open", help="Serve a live meshcat viewer until Ctrl-C.")] = False,
    geometry: Annotated[str, typer.Option(help="Which geometry to show: visual or collision.")] = "visual",
):
    """Show a spec's initial scene (or a plan's animation) in meshcat, as standalone HTML or live."""
    with guarded():
        if geometry not in ("visual", "collision"):
            raise typer.BadParameter("--geometry must be `visual` or `collision`")
        if html is None and not open_viewer:
            raise typer.BadParameter("give --html FILE, --open, or both")
        if path.suffix == ".json":
            from taskc.cli.plan_commands import view_plan

            view_plan(path, html, geometry, open_viewer)
            return
        world = build_world(path)
        q = world.initial_configuration()
        if html is not None:
            from taskc.world.viewer import scene_html

            written = scene_html(world, q, html, geometry)
            console.print(f"wrote {written} ({written.stat().st_size / 1e6:.1f} MB): open it in a browser")
        if open_viewer:
            serve_live(world, [q], geometry)


def serve_live(world: World, qs: list[np.ndarray], geometry: str = "visual", period_s: float = 0.02) -> None:
    """Serve a live meshcat viewer showing ``qs`` (looping if several) until Ctrl-C or SIGTERM.

    The meshcat server is a child process: it is stopped on the way out, also when the
    command is terminated (``timeout``, a CI job's cancel), not only on Ctrl-C.
    """
    import signal

    from taskc.world.viewer import meshcat_visualizer

    def terminate(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        with meshcat_visualizer(world, geometry) as (visualizer, _):
            console.print(f"live viewer at {visualizer.viewer.url()} (Ctrl-C to stop)")
            while True:
                for q in qs:
                    visualizer.display(q)
                    time.sleep(period_s)
                if len(qs) == 1:
                    time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
