"""meshcat views of a World: a still scene or an animation, saved as one standalone HTML page.

The page embeds every mesh, so it opens in any browser with no server. The
geometry shown is the World's visual model (``geometry="collision"`` shows the
collision model instead: smaller pages, and what the planner really checks).
"""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import numpy as np
import pinocchio as pin

from taskc.artifacts import write_atomically
from taskc.world.world import World


@contextlib.contextmanager
def meshcat_visualizer(world: World, geometry: str = "visual"):
    """A pinocchio MeshcatVisualizer of ``world`` on a private meshcat server, stopped on exit.

    Yields ``(visualizer, geometry_model)``, the camera aimed at the scene.

    meshcat prints its URL on stdout: that is swallowed so ``--json`` output stays clean.
    """
    import meshcat
    from pinocchio.visualize import MeshcatVisualizer

    geometry_model = world.collision_model if geometry == "collision" else world.visual_model
    visualizer = MeshcatVisualizer(world.model, geometry_model, geometry_model)
    with contextlib.redirect_stdout(io.StringIO()):
        viewer = meshcat.Visualizer()
    try:
        visualizer.initViewer(viewer=viewer, open=False)
        visualizer.loadViewerModel(rootNodeName=world.spec.name)
        _aim_camera(world, visualizer)
        yield visualizer, geometry_model
    finally:
        process = getattr(viewer.window, "server_proc", None)
        if process is not None:
            process.kill()
            process.wait()


def _aim_camera(world: World, visualizer) -> None:
    """Look at the middle of the robots' bases and the objects, from a front-right high view."""
    q = world.initial_configuration()
    points = [np.array(r.base_pose.position) for r in world.spec.robots]
    points += [world.object_pose(q, name).translation for name in world.objects]
    target = np.mean(points, axis=0)
    spread = max(0.6, float(np.max(np.linalg.norm(np.array(points) - target, axis=1))))
    offset = spread * np.array([2.0, -1.6, 1.4])
    viewer = visualizer.viewer
    # meshcat orbits around the origin of /Cameras/default; its child is y-up (three.js): (x, z, -y).
    viewer["/Cameras/default"].set_transform(pin.SE3(np.eye(3), target).homogeneous)
    viewer["/Cameras/default/rotated/<object>"].set_property("position", [offset[0], offset[2], -offset[1]])


def scene_html(world: World, q: np.ndarray, path: str | Path, geometry: str = "visual") -> Path:
    """Write the scene at configuration ``q`` as a standalone HTML page; returns its path."""
    with meshcat_visualizer(world, geometry) as (visualizer, _):
        visualizer.display(q)
        return write_atomically(path, visualizer.viewer.static_html())


def animation_html(world: World, times: np.ndarray, qs: np.ndarray, path: str | Path,
                   geometry: str = "visual", fps: float = 30.0) -> Path:
    """Write an animation of the trajectory ``(times[i], qs[i])`` resampled at ``fps`` as HTML.

    Configurations between samples are interpolated on the configuration manifold
    (``pin.interpolate``), so object quaternions stay unit.
    """
    with meshcat_visualizer(world, geometry) as (visualizer, geometry_model):
        _record(world, visualizer, geometry_model, np.asarray(times, dtype=float), np.asarray(qs, dtype=float), fps)
        return write_atomically(path, visualizer.viewer.static_html())


def _record(world: World, visualizer, geometry_model, times: np.ndarray, qs: np.ndarray, fps: float) -> None:
    from meshcat.animation import Animation

    geometry_data = pin.GeometryData(geometry_model)
    data = world.model.createData()
    animation = Animation(default_framerate=fps)
    frame_times = np.arange(times[0], times[-1] + 0.5 / fps, 1.0 / fps)
    node_names = [visualizer.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in geometry_model.geometryObjects]
    for frame_index, t in enumerate(frame_times):
        q = _sample(world.model, times, qs, min(t, times[-1]))
        pin.forwardKinematics(world.model, data, q)
        pin.updateGeometryPlacements(world.model, data, geometry_model, geometry_data)
        with animation.at_frame(visualizer.viewer, frame_index) as frame:
            for index, name in enumerate(node_names):
                transform = geometry_data.oMg[index].homogeneous
                scale = np.diag(np.append(geometry_model.geometryObjects[index].meshScale, 1.0))
                frame[name].set_transform(transform @ scale)
    visualizer.display(qs[0])
    visualizer.viewer.set_animation(animation, play=True, repetitions=0)


def _sample(model: pin.Model, times: np.ndarray, qs: np.ndarray, t: float) -> np.ndarray:
    index = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2))
    span = times[index + 1] - times[index]
    alpha = 0.0 if span <= 0 else (t - times[index]) / span
    return pin.interpolate(model, qs[index], qs[index + 1], float(np.clip(alpha, 0.0, 1.0)))
