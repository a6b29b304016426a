"""``taskc run``: load a bundle, build the simulation, inject the faults, supervise, report.

:func:`run_bundle` is the library entry point (the CLI is a thin layer over it):

1. the bundle is loaded and verified (:func:`taskc.control.bundle.load_bundle`); its spec
   is found and checked by sha256 (the runtime needs the spec's models, and rebuilds the
   constraint graph from it for estimation: its hash must be the plan's);
2. the faults file, if any, is validated and checked against the spec and the bundle's
   segments (:mod:`taskc.run.faults`);
3. the simulation starts at the plan's first configuration, with the faults of the
   simulated world applied (an object not where the spec says, joint calibration
   offsets, friction changes); vision is built with its own (extrinsics, noise, latency,
   dropout);
4. the :class:`~taskc.run.supervisor.Supervisor` runs every segment; slips are applied
   when their grasp closes, drops when their segment reaches their fraction;
5. with recovery on (``recover``, or the spec's ``controller.recovery.enabled``), a recoverable
   failure is followed by replans from the estimated state (:mod:`taskc.run.recovery`);
6. the report (:mod:`taskc.run.report`) compares the simulated objects with the spec's
   goal, and the plots and the HTML animation of the executed run are written.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from taskc.control.bundle import Bundle, BundleSegment, load_bundle
from taskc.errors import ArtifactError, TaskcError
from taskc.run import faults as fault_types
from taskc.run.report import (
    Failure,
    ObjectReport,
    PoseError,
    RecoveryAttempt,
    RunReport,
    RunSettings,
    SegmentReport,
    Timing,
)
from taskc.run.sim import SimSettings, Simulation
from taskc.run.supervisor import RunLog, Supervisor, SupervisorSettings
from taskc.world import World


class RunError(TaskcError):
    """A run cannot start: its inputs (bundle, spec, faults, options) do not fit together."""


@dataclass(frozen=True)
class RunOptions:
    """How to run (``taskc run`` options)."""

    seed: int = 0
    vision: str = "render"  # "render" | "oracle"
    no_vs: bool = False
    grasp_mode: str = "friction"
    physics_hz: float = 1000.0
    gui: bool = False
    meshcat: bool = False  # stream the executed motion to a live meshcat viewer
    faults_file: Path | None = None
    position_tolerance_m: float = 5e-3
    angle_tolerance_rad: float = float(np.radians(3.0))
    supervisor: SupervisorSettings = field(default_factory=SupervisorSettings)
    #: replan after a recoverable failure (None: the spec's ``controller.recovery.enabled``)
    recover: bool | None = None


@dataclass
class RunResult:
    report: RunReport
    log: RunLog
    world: World
    directory: Path | None
    files: dict[str, Path]


#: (spec path, spec sha256) -> (world, constraint graph), for the runs of this process (:func:`run_scene`)
_SCENES: dict[tuple[str, str], tuple[World, object]] = {}


def run_scene(spec: Path, sha256: str) -> tuple[World, object]:
    """The world and constraint graph a run of ``spec`` (content ``sha256``) uses, built once per process.

    A run only reads them (the world's and the projector's kinematics scratch data are
    overwritten before every use), so the runs of a campaign's worker, a VS and a no-VS run
    per trial, share one build (about 5-8 s each: URDF meshes, graph pruning) instead of
    building their own; a spec edited on disk has another sha256, hence its own entry.
    """
    from taskc.graph import build_graph
    from taskc.world import build_world

    key = (str(Path(spec).resolve()), sha256)
    if key not in _SCENES:
        if len(_SCENES) >= 4:
            _SCENES.pop(next(iter(_SCENES)))
        world = build_world(spec)
        _SCENES[key] = (world, None if world.bases else build_graph(world))
    return _SCENES[key]


def bundle_spec(bundle: Bundle) -> Path:
    """The bundle's spec file, checked by sha256 (a spec edited after compiling is refused)."""
    from taskc.plan.artifact import file_sha256

    path = Path(bundle.manifest.spec.path)
    if not path.is_file():
        raise ArtifactError(f"bundle {bundle.path}: its spec {path} is not found; the runtime needs the spec's "
                            "models (URDFs, shapes): compile the plan again where the spec is")
    if file_sha256(path) != bundle.manifest.spec.sha256:
        raise ArtifactError(f"bundle {bundle.path}: the spec {path} changed since the bundle was compiled "
                            "(sha256 differs): plan and compile it again (`taskc run SPEC --sim` does both)")
    return path


def _faults(options: RunOptions, world: World, bundle: Bundle) -> list:
    if options.faults_file is None:
        return []
    document = fault_types.load_faults(options.faults_file)
    fault_types.check_faults_against(document, world, [s.kind for s in bundle.segments])
    return list(document.content.faults)


def _true_initial(world: World, q_plan: np.ndarray, faults: list) -> np.ndarray:
    """The simulated world's first configuration: the plan's, objects displaced by their pose errors."""
    q = np.array(q_plan, dtype=float)
    for fault in faults:
        if isinstance(fault, fault_types.ObjectPoseError):
            pose = world.object_pose(q, fault.object)
            position, rotation = fault.apply(pose.translation, pose.rotation)
            world.set_object_pose(q, fault.object, pin.SE3(rotation, position))
    return q


def _sim_settings(options: RunOptions, faults: list, world: World) -> SimSettings:
    """The simulation's settings; a joint offset's short name (``panda_joint2``) is resolved to its
    scoped one (``panda/panda_joint2``), as the cross-check allowed."""
    offsets: dict[str, float] = {}
    names = None
    for fault in faults:
        if isinstance(fault, fault_types.JointOffset):
            names = names or fault_types.FaultNames.of(world)
            joint = names.resolve("joint", fault.joint) or fault.joint
            offsets[joint] = offsets.get(joint, 0.0) + fault.offset_rad
    return SimSettings(physics_hz=options.physics_hz, grasp_mode=options.grasp_mode, gui=options.gui,
                       joint_offsets=offsets)


def _apply_friction_changes(sim: Simulation, faults: list) -> None:
    from taskc.run.sim_bodies import body_friction
    from taskc.spec.models import Friction

    for fault in faults:
        if not isinstance(fault, fault_types.FrictionChange):
            continue
        name = fault.object if fault.object is not None else sim.surface_body(fault.surface)
        current = body_friction(sim.client, sim.body_id(name))
        sim.set_friction(name, Friction(lateral=current.lateral * fault.lateral_friction_factor,
                                        spinning=current.spinning, rolling=current.rolling))


def _slip_hook(sim: Simulation, bundle: Bundle, faults: list) -> Callable[[int, str, str], None]:
    """Apply each slip fault when its grasp closes: ``T_gripper_object ← (p + o, R_e R)`` in gripper axes."""
    slips = [f for f in faults if isinstance(f, fault_types.Slip)]
    grasp_segments = [s.index for s in bundle.segments if s.kind == "grasp"]
    done: set[int] = set()

    def on_grasp(index: int, gripper: str, obj: str) -> None:
        for k, slip in enumerate(slips):
            wanted = grasp_segments[0] if slip.after == "first_grasp" and grasp_segments else slip.after
            if k in done or slip.object != obj or wanted != index:
                continue
            done.add(k)
            T_world_gripper = sim.frame_pose(gripper)
            T_gripper_object = T_world_gripper.actInv(sim.object_poses()[obj])
            position, rotation = slip.apply(T_gripper_object.translation, T_gripper_object.rotation)
            attached = sim.attached(gripper)
            if attached:
                sim.detach(gripper)
            sim.set_object_pose(obj, T_world_gripper * pin.SE3(rotation, position))
            if attached:
                sim.attach(gripper, obj)

    return on_grasp


def _drop_hook(sim: Simulation, bundle: Bundle, faults: list) -> Callable[[int, int], None]:
    """Open the gripper holding the object at ``at_fraction`` of segment ``segment`` (issue 14's ``drop``)."""
    drops = [f for f in faults if isinstance(f, fault_types.Drop)]
    done: set[int] = set()

    def on_tick(index: int, k: int) -> None:
        for n, drop in enumerate(drops):
            if n in done or drop.segment != index:
                continue
            segment = bundle.segments[index]
            if k < drop.at_fraction * max(segment.ticks - 1, 1):
                continue
            done.add(n)
            for gripper, _handle in segment.roles.held_at_start:
                if sim.attached(gripper) == drop.object:
                    sim.detach(gripper)
                sim.command_gripper(gripper, "open")

    return on_tick


class VisionFeed:
    """The run's vision (rendered or oracle) with the faults' noise, latency, extrinsics and dropout windows.

    ``vision_noise`` (standard deviations and constant biases), ``vision_latency`` and
    ``camera_extrinsic_error`` apply for the whole run; a ``vision_dropout`` applies inside
    its window (``from_s``-``to_s`` of run time, or its ``segment``), the whole run without one.
    """

    def __init__(self, mode: str, sim: Simulation, faults: list, seed: int):
        from taskc.run.vision import OracleVision, RenderedVision, VisionNoise

        noise = {"seed": seed}
        extrinsics: dict[str, pin.SE3] = {}
        self.windows: list = []
        cameras = [f"{r.name}/{r.camera.name}" for r in sim.world.spec.robots if r.camera is not None]
        for fault in faults:
            if isinstance(fault, fault_types.CameraExtrinsicError):
                name = self._camera(fault.camera, cameras)
                extrinsics[name] = pin.SE3(fault.rotation(), np.asarray(fault.offset_m, dtype=float))
            elif isinstance(fault, (fault_types.VisionNoise, fault_types.VisionLatency, fault_types.VisionDropout)):
                if fault.camera is not None and len(cameras) > 1:
                    raise RunError(f"a `{fault.type}` fault for one camera ({fault.camera}) of several is not "
                                   "supported: vision faults apply to every camera; drop `camera`")
                if isinstance(fault, fault_types.VisionNoise):
                    noise.update(position_sigma_m=fault.position_m, angle_sigma_rad=float(np.radians(fault.angle_deg)),
                                 bias_position_m=tuple(fault.bias_position_m),
                                 bias_rotation=tuple(np.radians(fault.bias_rotation_deg)))
                elif isinstance(fault, fault_types.VisionLatency):
                    noise["latency_s"] = fault.latency_s
                else:
                    self.windows.append(fault)
        self.base = VisionNoise(**noise)
        source = RenderedVision if mode == "render" else OracleVision
        if mode == "render" and not cameras:
            raise RunError(f"spec `{sim.world.spec.name}` has no camera: `--vision render` needs one "
                           "(robots[].camera), or run with `--vision oracle` or `--no-vs`")
        self.vision = source(sim, self.base, extrinsics)
        self.sim = sim
        self.segment = 0
        self._dropout = 0.0

    @staticmethod
    def _camera(name: str, cameras: list[str]) -> str:
        matches = [c for c in cameras if c == name or c.split("/", 1)[1] == name]
        if len(matches) != 1:
            raise RunError(f"camera `{name}` is {'ambiguous' if matches else 'not in the spec'} "
                           f"(cameras: {', '.join(cameras) or 'none'})")
        return matches[0]

    def _dropout_now(self, t: float) -> float:
        probability = 0.0
        for window in self.windows:
            inside = (window.segment is None or window.segment == self.segment) and \
                (window.from_s is None or t >= window.from_s) and (window.to_s is None or t < window.to_s)
            if inside:
                probability = max(probability, window.probability)
        return probability

    def poll(self, t: float) -> list:
        """The observations published by now (images taken at the cameras' rates)."""
        dropout = self._dropout_now(t)
        if dropout != self._dropout:
            from dataclasses import replace

            self.vision.set_noise(replace(self.base, dropout=dropout))
            self._dropout = dropout
        return self.vision.update()

    def rates_hz(self) -> dict[str, float]:
        return {camera.frame: float(camera.spec.rate_hz) for camera in self.vision.cameras}


def _object_reports(world: World, sim: Simulation) -> list[ObjectReport]:
    goals = world.goal_object_poses()
    out = []
    for name, pose in sim.object_poses().items():
        goal = goals.get(name)
        if goal is None:
            out.append(ObjectReport(name=name, position_error_m=None, angle_error_rad=None))
            continue
        error = pin.log6(goal.actInv(pose)).vector
        out.append(ObjectReport(name=name, position_error_m=float(np.linalg.norm(goal.translation - pose.translation)),
                                angle_error_rad=float(np.linalg.norm(pin.log3(goal.rotation.T @ pose.rotation)))
                                if np.all(np.isfinite(error)) else None))
    return out


def _segment_reports(log: RunLog) -> list[SegmentReport]:
    out = []
    for s in log.segments:
        error = None if s.final_task_error is None else PoseError(position_m=s.final_task_error[0],
                                                                  angle_rad=min(s.final_task_error[1], np.pi))
        out.append(SegmentReport(index=s.index, transition=s.transition, kind=s.kind, ok=s.ok,
                                 state_reached=s.state_reached, t_start_s=s.t_start,
                                 duration_s=max(s.t_end - s.t_start, 0.0), planned_duration_s=s.planned_duration_s,
                                 visual_servoing=s.visual_servoing, task_error=error))
    return out


def _recovery_on(options: RunOptions, world: World) -> bool:
    return world.spec.controller.recovery.enabled if options.recover is None else options.recover


def _recover(world: World, graph, sim: Simulation, vision, supervisor: Supervisor, options: RunOptions,
             out_dir: str | Path | None, on_record) -> tuple[RunLog, list]:
    """Recovery attempts after the first run's failure (plans and bundles under ``out_dir/recovery``,
    else a temporary directory); the merged log and the attempts."""
    import tempfile

    from taskc.run import recovery

    settings = world.spec.controller.recovery
    with contextlib.ExitStack() as stack:
        work = Path(out_dir) / "recovery" if out_dir is not None else \
            Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="taskc-recovery-")))

        def on_tick(index: int, k: int) -> None:
            if vision is not None:
                vision.segment = -1  # dropout windows of the first plan's segments do not apply

        context = recovery.RecoveryContext(
            world, graph, sim, vision.poll if vision else (lambda t: []), use_vision=vision is not None,
            seed=options.seed, attempts=settings.attempts, timeout_s=settings.timeout_s, work_dir=work,
            supervisor_kwargs={"settings": options.supervisor, "on_tick": on_tick, "on_record": on_record})
        attempts = recovery.recover(context, supervisor)
    return recovery.merged_log(supervisor.log, attempts), attempts


def _attempt_report(attempt) -> RecoveryAttempt:
    failure = attempt.failure
    return RecoveryAttempt(
        index=attempt.index, cause=attempt.cause, failed_segment=attempt.failed_segment,
        t_start_s=attempt.t_start, seed=attempt.seed, estimated_state=attempt.estimated_state,
        planning_time_s=attempt.planning_time_s, outcome=attempt.outcome,
        failure=None if failure is None else Failure(segment=failure.segment, cause=failure.cause,
                                                     message=f"recovery attempt {attempt.index}: "
                                                             f"{failure.message}"),
        segments=[] if attempt.log is None else _segment_reports(attempt.log))


def run_bundle(bundle_dir: str | Path, options: RunOptions | None = None, out_dir: str | Path | None = None,
               progress: Callable[[int, BundleSegment], None] | None = None,
               on_viewer: Callable[[str], None] | None = None) -> RunResult:
    """Run the bundle in ``bundle_dir`` in simulation; write the report, plots and HTML to ``out_dir``.

    With ``options.meshcat`` the executed motion is streamed to a live meshcat viewer whose
    URL is given to ``on_viewer`` before the run starts.
    """
    options = options or RunOptions()
    bundle = load_bundle(bundle_dir)
    world, graph = run_scene(bundle_spec(bundle), bundle.manifest.spec.sha256)
    if world.bases:  # legged robots stand in their own simulation (issue 12)
        raise RunError(f"bundle {bundle.path}: robot(s) {', '.join(world.bases)} stand on their feet; this runtime "
                       "runs fixed-base robots: run it with taskc.run.legged.run_legged_bundle (docs/humanoid.md)")
    if world.planar_bases:  # PyBullet loads each robot fixed at its base pose (issue 11)
        raise RunError(f"bundle {bundle.path}: robot(s) {', '.join(world.planar_bases)} have a planar (mobile) base, "
                       "which this runtime cannot move (it loads every robot fixed at its base_pose); the plan and "
                       "the bundle are valid (`taskc check` verifies the plan), but no simulation runs them yet")
    if bundle.manifest.plan.graph_hash and bundle.manifest.plan.graph_hash != graph.hash:
        raise ArtifactError(f"bundle {bundle.path}: its plan was made on graph {bundle.manifest.plan.graph_hash[:12]},"
                            f" the spec now gives {graph.hash[:12]}: plan and compile again")
    faults = _faults(options, world, bundle)
    steps = options.physics_hz / bundle.manifest.control.rate_hz
    if steps < 1 or abs(steps - round(steps)) > 1e-9:
        raise RunError(f"physics at {options.physics_hz:g} Hz is not a whole multiple of the bundle's control rate "
                       f"({bundle.manifest.control.rate_hz:g} Hz): use e.g. --physics-hz "
                       f"{2 * bundle.manifest.control.rate_hz:g}")
    use_vision = not options.no_vs
    started = time.perf_counter()
    with contextlib.ExitStack() as stack:
        sim = stack.enter_context(Simulation(world, _sim_settings(options, faults, world)))
        on_record = None
        if options.meshcat:
            from taskc.world.viewer import meshcat_visualizer

            visualizer, _ = stack.enter_context(meshcat_visualizer(world, "collision"))
            if on_viewer is not None:
                on_viewer(visualizer.viewer.url())

            def on_record(t, q):
                visualizer.display(q)
        sim.reset(_true_initial(world, bundle.segment_data(0).q[0], faults))
        _apply_friction_changes(sim, faults)
        vision = VisionFeed(options.vision, sim, faults, options.seed) if use_vision else None
        drop = _drop_hook(sim, bundle, faults)

        def on_tick(index: int, k: int) -> None:
            drop(index, k)
            if vision is not None:
                vision.segment = index

        supervisor = Supervisor(world, graph, bundle, sim, vision.poll if vision else (lambda t: []),
                                use_vision=use_vision, settings=options.supervisor,
                                on_tick=on_tick, on_grasp=_slip_hook(sim, bundle, faults), on_record=on_record)
        loop_started, simulated_before = time.perf_counter(), sim.time
        log = supervisor.run(progress)
        attempts = None
        if _recovery_on(options, world):
            log, attempts = _recover(world, graph, sim, vision, supervisor, options, out_dir, on_record)
        loop_wall = time.perf_counter() - loop_started
        wall = time.perf_counter() - started
        objects = _object_reports(world, sim)
        simulated = sim.time - simulated_before
        camera_rates = vision.rates_hz() if vision else {}
    failure = log.failure
    misplaced = [o for o in objects if o.position_error_m is not None
                 and (o.position_error_m > options.position_tolerance_m
                      or (o.angle_error_rad or 0.0) > options.angle_tolerance_rad)]
    if failure is None and misplaced:
        from taskc.run.report import FailureCause
        from taskc.run.supervisor import Failure as LogFailure

        worst = max(misplaced, key=lambda o: o.position_error_m)
        failure = LogFailure(None, FailureCause.ERROR_BEYOND_BOUND,
                             f"`{worst.name}` ends {worst.position_error_m * 1e3:.1f} mm / "
                             f"{np.degrees(worst.angle_error_rad or 0.0):.1f}° from its goal (tolerance "
                             f"{options.position_tolerance_m * 1e3:g} mm / "
                             f"{np.degrees(options.angle_tolerance_rad):g}°)")
    ticks = np.asarray(log.tick_wall_s) if log.tick_wall_s else np.zeros(1)
    report = RunReport(
        success=failure is None,
        failure=None if failure is None else Failure(segment=failure.segment, cause=failure.cause,
                                                     message=failure.message),
        settings=RunSettings(bundle=str(bundle_dir), seed=options.seed, vision=options.vision,
                             grasp=options.grasp_mode, no_vs=options.no_vs,
                             control_rate_hz=bundle.manifest.control.rate_hz, physics_rate_hz=options.physics_hz,
                             camera_rates_hz=camera_rates, goal_position_tolerance_m=options.position_tolerance_m,
                             goal_angle_tolerance_rad=options.angle_tolerance_rad,
                             faults_file=None if options.faults_file is None else str(options.faults_file),
                             faults=faults),
        segments=_segment_reports(supervisor.log),
        objects=objects,
        timing=Timing(ticks=len(log.tick_wall_s), simulated_s=simulated, wall_s=wall,
                      tick_p50_s=float(np.percentile(ticks, 50)), tick_p95_s=float(np.percentile(ticks, 95)),
                      real_time_factor=simulated / loop_wall if loop_wall > 0 else 0.0),
        attempts=None if attempts is None else [_attempt_report(a) for a in attempts],
    )
    files: dict[str, Path] = {}
    directory = None
    if out_dir is not None:
        from taskc.run.outputs import write_outputs

        directory = Path(out_dir)
        files = write_outputs(directory, report, log, world)
    return RunResult(report, log, world, directory, files)
