"""Runtime benchmark: simulation speed without rendering, and the cost of a rendered camera frame.

Usage (repo root): ``.venv/bin/python benchmarks/run_bench.py [--quick]``.

For every example spec:

* **physics**: the robots hold their initial configuration under position control, the
  physics at 1 kHz and a joint command every 2 ms (500 Hz control, no controller: the
  simulation's own cost); printed as physics steps/s and the real-time factor. With the
  oracle vision polled every tick besides.
* **render + detect**: for each camera, the scene's first object tag is put 0.3 m in front
  of it, facing it (the object teleported, physics not stepped), and frames are rendered
  by TinyRenderer at the spec camera's resolution, whole and cropped to the tag's window
  (what the runtime renders), and searched by pupil-apriltags; printed as median
  milliseconds per frame and the detection's error against the truth.
* **rendered loop**: physics and control as above with the cameras rendered at 10 Hz, at
  the initial configuration: the real-time factor (the issue asks at least 1 with one
  camera), rendering whole frames (the cost whatever the view), and rendering the tags'
  windows only, as the runtime does (nothing is rendered while no tag is in view); and
  with the first tagged object held (fixed grasp) at its first handle, its tag in view.

Medians on a noisy 2-core machine: compare figures of one invocation, not across days.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SPECS = ["panda_pick_place", "hpp_panda_box", "dual_panda_box_flip"]
CONTROL_DT = 0.002
TAG_DISTANCE = 0.3


def hold_loop(sim, seconds: float, poll=None) -> float:
    """Hold the current configuration for ``seconds`` of simulated time; the real-time factor."""
    from taskc.run.sim import JointCommand

    rows = [sim.joint_names.index(name) for name in sim.commanded_joints]
    command = JointCommand(sim.measure().positions[rows], np.zeros(len(rows)))
    start, started = sim.time, time.perf_counter()
    while sim.time - start < seconds - 1e-9:
        sim.apply(command)
        sim.step(CONTROL_DT)
        sim.measure()
        if poll is not None:
            poll()
    return (sim.time - start) / (time.perf_counter() - started)


def place_tag_in_view(sim, vision, camera) -> int | None:
    """Teleport the first object with a tag so that it faces ``camera`` at TAG_DISTANCE; its id."""
    world = sim.world
    for placement in vision.placements.values():
        obj = placement.frame.split("/", 1)[0]
        if obj not in world.objects:
            continue
        q = world.initial_configuration()
        T_tag_object = world.frame_pose(q, placement.frame).actInv(
            world.frame_pose(q, world.objects[obj].frame_id)
        )
        T_camera_tag = pin.SE3(
            pin.rpy.rpyToMatrix(np.pi, 0.0, 0.3), np.array([0.0, 0.0, TAG_DISTANCE])
        )
        sim.set_object_pose(obj, vision.camera_pose(camera) * T_camera_tag * T_tag_object)
        return placement.tag_id
    return None


def render_figures(sim, frames: int) -> list[str]:
    from taskc.run.vision import RenderedVision

    vision = RenderedVision(sim)
    lines = []
    for camera in vision.cameras:
        tag_id = place_tag_in_view(sim, vision, camera)
        window = vision.tag_window(camera)
        full_ms, cropped_ms, detect_ms, errors = [], [], [], []
        for _ in range(frames):
            started = time.perf_counter()
            vision.render(camera)
            rendered = time.perf_counter()
            image = vision.render(camera, window)
            cropped = time.perf_counter()
            found = dict(vision.detect(camera, image, window))
            full_ms.append(1e3 * (rendered - started))
            cropped_ms.append(1e3 * (cropped - rendered))
            detect_ms.append(1e3 * (time.perf_counter() - cropped))
            if tag_id in found:
                truth = vision.true_tag_pose(camera, tag_id)
                errors.append(
                    1e3 * float(np.linalg.norm(found[tag_id].translation - truth.translation))
                )
        i = camera.spec.intrinsics
        error = f"{statistics.median(errors):.2f} mm" if errors else "not detected"
        lines.append(
            f"  {camera.frame}, {i.width}x{i.height}, tag {tag_id} at {TAG_DISTANCE} m: "
            f"render full "
            f"{statistics.median(full_ms):.1f} ms, cropped to {window.width}x{window.height} "
            f"{statistics.median(cropped_ms):.1f} ms; "
            f"detect {statistics.median(detect_ms):.1f} ms; "
            f"error {error}"
        )
    return lines


def hold_object_in_view(sim) -> str | None:
    """Attach the first tagged object, at its first handle, to the first camera robot's gripper."""
    world = sim.world
    robot = next(r for r in world.spec.robots if r.camera is not None)
    obj = next((o for o in world.spec.objects if o.tags and o.handles), None)
    if obj is None or not robot.grippers:
        return None
    q = world.initial_configuration()
    handle = world.frame_pose(q, f"{obj.name}/{obj.handles[0].name}")
    gripper = f"{robot.name}/{robot.grippers[0].name}"
    T_handle_object = handle.actInv(world.object_pose(q, obj.name))
    sim.set_object_pose(obj.name, sim.frame_pose(gripper) * T_handle_object)
    sim.attach(gripper, obj.name)
    return f"{obj.name} held by {gripper}"


def rendered_loop_figures(world, seconds: float) -> str:
    """Real-time factors of the hold loop, cameras rendered: whole, windows, an object held."""
    from taskc.run.sim import SimSettings, Simulation
    from taskc.run.vision import RenderedVision

    factors = []
    for crop in (False, True):
        with Simulation(world) as sim:
            vision = RenderedVision(sim, crop=crop)
            factors.append(hold_loop(sim, seconds, vision.update))
    text = (f"  + {len(vision.cameras)} rendered camera(s) at 10 Hz: real-time factor "
            f"{factors[0]:5.2f} rendering whole frames, {factors[1]:5.2f} rendering tag windows "
            "only (no tag in view: no rendering)")
    with Simulation(world, SimSettings(grasp_mode="fixed")) as sim:
        held = hold_object_in_view(sim)
        if held is None:
            return text
        vision = RenderedVision(sim)
        seen = []
        factor = hold_loop(sim, seconds, lambda: seen.extend(vision.update()))
    return (text + f"\n  + the same, {held}: real-time factor {factor:5.2f}, "
            f"{len(seen)} detections in {seconds:g} s")


def with_camera_rate(text: str, rate_hz: float) -> str:
    """The spec text with every camera at ``rate_hz`` (written after its intrinsics)."""
    lines = []
    for line in text.splitlines(keepends=True):
        lines.append(line)
        if line.lstrip().startswith("intrinsics:"):
            lines.append(" " * (len(line) - len(line.lstrip())) + f"rate_hz: {rate_hz}\n")
    return "".join(lines)


def main() -> int:
    from taskc.run.sim import Simulation
    from taskc.run.vision import OracleVision
    from taskc.spec.loader import load_spec_text
    from taskc.world import build_world

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter runs, fewer frames")
    args = parser.parse_args()
    seconds, frames = (1.0, 3) if args.quick else (4.0, 10)
    for name in SPECS:
        path = ROOT / "specs" / f"{name}.yaml"
        world = build_world(path)
        print(f"{name}:")
        with Simulation(world) as sim:
            factor = hold_loop(sim, seconds)
            print(
                f"  physics 1 kHz, control 500 Hz: {factor * 1000:8.0f} physics steps/s, "
                f"real-time factor {factor:5.1f}"
            )
            if any(r.camera for r in world.spec.robots):
                oracle = OracleVision(sim)
                factor = hold_loop(sim, seconds, oracle.update)
                print(
                    f"  + oracle vision every tick:    {factor * 1000:8.0f} physics steps/s, "
                    f"real-time factor {factor:5.1f}"
                )
                for line in render_figures(sim, frames):
                    print(line)
        if any(r.camera for r in world.spec.robots):
            slow_text = with_camera_rate(path.read_text(), 10.0)
            print(rendered_loop_figures(build_world(load_spec_text(slow_text, path)), seconds))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
