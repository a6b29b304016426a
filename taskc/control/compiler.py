"""Compile a plan into a controller bundle: one PlaCo task stack per segment (paper IV-B, Fig. 5-6).

For each segment of the plan:

1. find what the transition is about (its *roles*): the grasp created (grasp), removed
   (release), the held object and the surface it leaves or reaches (lift, put), the
   object held by two grippers (loop); from the constraint graph's states when given,
   else from the geometry of the plan's end configurations;
2. instantiate the template of the segment's kind: system tasks, the transition's
   task, the posture task; decide for each relative-pose task whether it is visual
   servoing (both ends carry features and the tags are predicted visible along the
   segment, :mod:`taskc.control.visibility`) or its non-visual fallback, and record why;
3. sample every task reference at the control rate (eq. 5: ``T*(t) = T(Γ(t))``): the
   robot joints for the posture task, the relative pose ``T_a_b`` for relative-pose tasks.

The result is a :class:`CompiledBundle`: a JSON-ready manifest and the arrays of each
segment, written to disk by :func:`taskc.control.bundle.write_bundle`.
"""

from __future__ import annotations

import hashlib
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from taskc.control.bundle import (
    BundleManifest,
    BundlePlanRef,
    BundleSegment,
    BundleSpecRef,
    CameraDescription,
    CameraIntrinsics,
    CompiledBundle,
    ControlSettings,
    EndCondition,
    EntryCondition,
    FingerJoint,
    FootContact,
    FrameRef,
    FrozenPose,
    GripperAction,
    GripperActions,
    GripperDescription,
    ObjectDescription,
    OmittedTask,
    PostureReference,
    PostureTask,
    RelativePoseTask,
    RobotDescription,
    SampledPose,
    SegmentRoles,
    SegmentVision,
    SupportPolygon,
    SurfaceDescription,
    SystemTask,
    TagDescription,
    Task,
    TemplateRef,
    VisibilityReport,
    VisionDecision,
)
from taskc.control.templates import (
    LEGGED_TASKS,
    TaskTemplate,
    Template,
    TemplateSet,
    load_templates,
)
from taskc.control.visibility import ENVIRONMENT, VisibilityChecker, cameras, tags
from taskc.errors import CompileError
from taskc.graph.balance import SUPPORT_MARGIN, balance_mode, foot_constraint, support_polygon
from taskc.graph.tolerances import CONTACT_DISTANCE, PolygonEdges, contact_radius
from taskc.plan.artifact import Plan, PlanSegment, read_plan, resolve_spec
from taskc.world import World

#: Residual (m, rad) under which a gripper is taken to coincide with a handle (geometric roles).
GRASP_TOLERANCE = 2e-3
#: Distance (m) under which an object surface is taken to lie on a support surface (one definition,
#: shared with the planner's placement test: :data:`taskc.graph.tolerances.CONTACT_DISTANCE`).
CONTACT_TOLERANCE = CONTACT_DISTANCE
#: Largest joint gap (rad or m) to the segment's first reference that a runtime accepts at entry. Visual
#: servoing moves the arm off the plan by design (a box slipped 1 cm / 8 deg in the hand turns the wrist
#: by 0.26 rad when the lift brings it back onto the plan); half a radian still catches a segment that
#: ended somewhere else.
ENTRY_JOINT_TOLERANCE = 0.5
#: Key of ``controller.gains`` giving the gain of a relative-pose task when it runs on vision (default: the
#: task's own gain). The paper keeps it low for its humanoid: the correction of an error seen at 30 Hz must
#: not jerk the robot (a TALOS servoing a 1.4 cm error at 20/s tipped over; at 2/s it holds).
VISION_GAIN = "visual_servoing"
#: Metres: the controller keeps a legged robot's CoM this far inside its support polygon, half the
#: planner's margin, so that the plan (at the planner's margin) is well inside what the hard constraint allows.
CONTROL_SUPPORT_MARGIN = SUPPORT_MARGIN / 2


# --------------------------------------------------------------------------- plan input


@dataclass(frozen=True)
class SegmentPath:
    """A plan segment as the compiler samples it: times relative to its start, world configurations."""

    index: int
    transition: str
    kind: str
    source_state: str
    target_state: str
    t_start: float
    duration: float
    times: np.ndarray  # relative to the segment start, seconds
    q: np.ndarray  # (N, nq) world configurations

    @classmethod
    def of(cls, segment: PlanSegment) -> SegmentPath:
        relative = segment.times - segment.times[0]
        return cls(segment.index, segment.transition, segment.kind, segment.source_state, segment.target_state,
                   float(segment.t_start), float(relative[-1]), relative, segment.q)


# --------------------------------------------------------------------------- roles


@dataclass
class Roles:
    """What a segment's transition is about."""

    held_start: set  # (gripper, handle) grasps at the segment start
    held_end: set
    source: str  # "graph" or "geometry"
    gripper: str | None = None
    handle: str | None = None
    object: str | None = None
    surface: str | None = None  # support surface, lift/put
    object_surface: str | None = None
    second_gripper: str | None = None  # loop with a double grasp
    notes: list[str] = field(default_factory=list)


def _graph_grasps(graph, state: str):
    states = getattr(graph, "states", None)
    if states is None or state not in states:
        return None
    return {tuple(g) for g in states[state].grasps}


def geometric_grasps(world: World, q: np.ndarray) -> set:
    """Every (gripper, handle) whose frames coincide at ``q`` (on the handle's mask)."""
    world.forward(q)
    found = set()
    for g, gi in world.grippers.items():
        for h, hi in world.handles.items():
            error = pin.log6(world.data.oMf[gi.frame_id].actInv(world.data.oMf[hi.frame_id])).vector
            if np.all(np.abs(error[np.array(hi.mask)]) < GRASP_TOLERANCE):
                found.add((g, h))
    return found


def segment_roles(world: World, seg: SegmentPath, graph=None) -> Roles:
    start = end = None
    source = "geometry"
    if graph is not None:
        start, end = _graph_grasps(graph, seg.source_state), _graph_grasps(graph, seg.target_state)
        if start is not None and end is not None:
            source = "graph"
    if start is None or end is None:
        start, end = geometric_grasps(world, seg.q[0]), geometric_grasps(world, seg.q[-1])
    roles = Roles(set(start), set(end), source)
    kind = seg.kind
    what = f"segment {seg.index} ({seg.transition})"
    if kind in ("grasp", "release"):
        changed = (end - start) if kind == "grasp" else (start - end)
        if not changed:
            # A waypoint state may carry the grasp on both sides in the graph; use the geometry then.
            geo_start, geo_end = geometric_grasps(world, seg.q[0]), geometric_grasps(world, seg.q[-1])
            changed = (geo_end - geo_start) if kind == "grasp" else (geo_start - geo_end)
            roles.source = "geometry"
        if len(changed) != 1:
            raise CompileError(f"{what}: a {kind} transition must {'create' if kind == 'grasp' else 'remove'} "
                               f"exactly one grasp; found {sorted(changed) or 'none'}")
        roles.gripper, roles.handle = next(iter(changed))
        roles.object = world.handles[roles.handle].object
    elif kind in ("lift", "put"):
        held = _by_robots(world, start & end or start | end)
        placed_q = seg.q[0] if kind == "lift" else seg.q[-1]
        best = None
        for g, h in sorted(held):
            obj = world.handles[h].object
            found = placement_of(world, placed_q, obj)
            if found is not None and (best is None or found[2] < best[4]):
                best = (g, h, found[0], found[1], found[2])
        if best is None:
            raise CompileError(f"{what}: no held object lies on a contact surface at the segment's "
                               f"{'start' if kind == 'lift' else 'end'} (held: {sorted(held) or 'nothing'})")
        roles.gripper, roles.handle, roles.object_surface, roles.surface = best[0], best[1], best[2], best[3]
        roles.object = world.handles[roles.handle].object
    elif kind == "loop":
        held = _by_robots(world, start & end)
        by_object: dict[str, list] = {}
        for g, h in sorted(held):
            by_object.setdefault(world.handles[h].object, []).append((g, h))
        double = [(obj, pairs) for obj, pairs in by_object.items() if len(pairs) >= 2]
        if double:
            obj, pairs = double[0]
            roles.object = obj
            (roles.gripper, roles.handle), (roles.second_gripper, _) = pairs[0], pairs[1]
    return roles


def _by_robots(world: World, grasps: set) -> set:
    """The grasps made by robots' grippers (an object's gripper, a magnet, has no actuator)."""
    return {(g, h) for g, h in grasps if world.grippers[g].object is None}


def template_kind(world: World, seg: SegmentPath, roles: Roles) -> str:
    """The template a segment is compiled with: its kind, except a grasp or release by an object's
    gripper (a magnet), which the robots make by moving the objects: an `other` motion."""
    if seg.kind in ("grasp", "release") and roles.gripper is not None \
            and world.grippers[roles.gripper].object is not None:
        roles.notes.append(f"{seg.kind} by `{roles.gripper}`, an object's gripper: compiled as a motion")
        return "other"
    return seg.kind


def placement_of(world: World, q: np.ndarray, obj: str):
    """``(object surface, support surface, distance)`` of the support the object lies on, or None.

    The planner's test (:mod:`taskc.graph.tolerances`): the object surface faces the support,
    its centre lies in the support polygon shrunk by the object polygon's radius, both within
    :data:`CONTACT_TOLERANCE` (the height above the support and the excess outside the
    shrunk polygon); the closest support in height wins.
    """
    world.forward(q)
    best = None
    for so in world.objects[obj].surfaces:
        T_o = world.data.oMf[world.surfaces[so].frame_id]
        margin = contact_radius(world.surfaces[so].vertices_2d)
        for name, support in world.surfaces.items():
            if support.owner == obj:
                continue
            T_s = world.data.oMf[support.frame_id]
            local = T_s.actInv(T_o)
            height = float(local.translation[2])
            facing = float(local.rotation[2, 2])
            if facing > -0.99 or height < -CONTACT_TOLERANCE:
                continue
            if not _inside(support.vertices_2d, local.translation[:2], margin):
                continue
            if best is None or abs(height) < best[2]:
                best = (so, name, abs(height))
    if best is None or best[2] > CONTACT_TOLERANCE:
        return None
    return best


def _inside(vertices: np.ndarray, point: np.ndarray, margin: float) -> bool:
    """``point`` within :data:`CONTACT_TOLERANCE` of the polygon ``vertices`` shrunk by ``margin``."""
    return PolygonEdges(vertices).excess(point, margin)[0] <= CONTACT_TOLERANCE


# --------------------------------------------------------------------------- sampling


def control_times(duration: float, rate_hz: float) -> np.ndarray:
    """Control ticks from 0 to ``duration`` included (the last tick is shortened to end exactly)."""
    dt = 1.0 / rate_hz
    count = max(1, math.ceil(duration / dt - 1e-9))
    times = np.arange(count + 1) * dt
    times[-1] = duration
    return times


def resample(world: World, times: np.ndarray, qs: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Configurations at times ``at``, geodesic interpolation (pin.interpolate) between plan knots."""
    index = np.clip(np.searchsorted(times, at, side="right") - 1, 0, len(times) - 2)
    span = times[index + 1] - times[index]
    alpha = np.clip(np.where(span > 0, (at - times[index]) / np.where(span > 0, span, 1), 0.0), 0.0, 1.0)
    out = np.empty((len(at), qs.shape[1]))
    model = world.model
    for k, (i, a) in enumerate(zip(index, alpha, strict=False)):
        out[k] = qs[i] if a == 0 else (qs[i + 1] if a == 1 else pin.interpolate(model, qs[i], qs[i + 1], float(a)))
    return out


def se3_to_xyzquat(T: pin.SE3) -> np.ndarray:
    return np.asarray(pin.SE3ToXYZQUAT(T), dtype=float)


def xyzquat_to_se3(row) -> pin.SE3:
    return pin.XYZQUATToSE3(np.asarray(row, dtype=float))


# --------------------------------------------------------------------------- the compiler


class _Compiler:
    def __init__(self, world: World, templates: TemplateSet, graph, visual_servoing: bool):
        self.world = world
        self.templates = templates
        self.graph = graph
        self.visual_servoing = visual_servoing
        self.rate = float(world.spec.controller.rate_hz)
        self.gains = dict(world.spec.controller.gains)
        self.cameras = cameras(world)
        self.tags = tags(world)
        self.checkers: dict[float, VisibilityChecker] = {}

    def checker(self, min_pixels: float) -> VisibilityChecker:
        if min_pixels not in self.checkers:
            self.checkers[min_pixels] = VisibilityChecker(self.world, min_pixels)
        return self.checkers[min_pixels]

    def robot_of_gripper(self, gripper: str) -> str:
        return self.world.grippers[gripper].robot

    # ---------------------------------------------------------------- one segment

    def segment(self, seg: SegmentPath, data_file: str) -> tuple[BundleSegment, dict[str, np.ndarray]]:
        world = self.world
        roles = segment_roles(world, seg, self.graph)
        kind = template_kind(world, seg, roles)
        template = self.templates[kind]
        times = control_times(seg.duration, self.rate)
        qs = resample(world, seg.times, seg.q, times)
        arrays: dict[str, np.ndarray] = {"t": times, "q": qs}
        robots = self.robots_involved()
        for robot in robots:
            arrays[f"posture__{robot}"] = qs[:, world.robot_q[robot]]
        tasks, omitted, omitted_relative = [], [], []
        for index, task in self.stack(template):
            built = self.task(seg, roles, task, index, times, qs, arrays, robots)
            if isinstance(built, OmittedTask):
                omitted.append(built)
                if task.type == "relative_pose":
                    omitted_relative.append(built.reason)
            else:
                tasks.append(built)
        decisions = [t.visual_servoing for t in tasks if isinstance(t, RelativePoseTask)]
        if decisions:
            reason = "; ".join(d.reason for d in decisions)
        elif any(t.type == "relative_pose" for t in template.tasks):
            reason = "; ".join(omitted_relative) or "the transition task was omitted"
        else:
            article = "an" if seg.kind[0] in "aeiou" else "a"
            reason = f"{article} `{seg.kind}` transition has no transition-specific task"
        segment = BundleSegment(
            index=seg.index,
            transition=seg.transition,
            kind=seg.kind,
            source_state=seg.source_state,
            target_state=seg.target_state,
            t_start=seg.t_start,
            duration_s=seg.duration,
            ticks=len(times),
            robots=robots,
            roles=SegmentRoles(source=roles.source, gripper=roles.gripper, handle=roles.handle,
                               object=roles.object, surface=roles.surface, object_surface=roles.object_surface,
                               second_gripper=roles.second_gripper,
                               held_at_start=sorted(roles.held_start), held_at_end=sorted(roles.held_end)),
            template=TemplateRef(kind=template.kind, file=str(self.templates.sources[kind])),
            visual_servoing=SegmentVision(used=any(d.used for d in decisions), reason=reason, tasks=decisions),
            tasks=tasks,
            omitted_tasks=omitted,
            gripper_actions=self.gripper_actions(template, roles),
            entry_condition=EntryCondition(
                state=seg.source_state, q_tolerance=ENTRY_JOINT_TOLERANCE,
                description="the estimated configuration is in the source state and every commanded joint "
                            "within q_tolerance (rad or m) of the reference at t = 0 (closed-loop corrections "
                            "move the robot off the plan by less; more means the previous segment failed)"),
            end_condition=EndCondition(
                state=seg.target_state, after_s=seg.duration, position_tolerance=1e-3, orientation_tolerance=1e-2,
                description="t >= after_s and every hard/scaled task error below tolerance"),
            data=data_file,
        )
        return segment, arrays

    def stack(self, template: Template) -> list[tuple[int, TaskTemplate]]:
        """The template's tasks with their indices; with a legged robot in the world, its balance tasks
        (``feet_contact``, ``com_in_support``) are level-1 tasks of every stack: added after the
        template's last level-1 task, index -1, when the template does not list them."""
        stack = list(enumerate(template.tasks))
        if not self.world.bases:
            return stack
        listed = {task.type for task in template.tasks}
        missing = [TaskTemplate(type=kind, level=1, priority="hard") for kind in LEGGED_TASKS if kind not in listed]
        at = max((i + 1 for i, (_, task) in enumerate(stack) if task.level == 1), default=0)
        return stack[:at] + [(-1, task) for task in missing] + stack[at:]

    def robots_involved(self) -> list[str]:
        """Every robot of the spec: each gets a stack on every segment (those not involved hold their posture)."""
        return [r.name for r in self.world.spec.robots]

    def gripper_actions(self, template: Template, roles: Roles) -> GripperActions:
        actions: dict[str, list[GripperAction]] = {"at_start": [], "at_end": []}
        if roles.gripper is not None and self.world.grippers[roles.gripper].object is None:
            robot_name, gripper_name = roles.gripper.split("/", 1)
            spec_robot = next(r for r in self.world.spec.robots if r.name == robot_name)
            gripper = next(g for g in spec_robot.grippers if g.name == gripper_name)
            for when in ("at_start", "at_end"):
                command = getattr(template.gripper, when)
                if command == "keep":
                    continue
                actions[when].append(GripperAction(gripper=roles.gripper, command=command, joints={
                    j.joint: (j.open if command == "open" else j.closed) for j in gripper.joints}))
        return GripperActions(**actions)

    # ---------------------------------------------------------------- one task

    def common_fields(self, task: TaskTemplate, index: int) -> dict:
        """The fields every task of the bundle has, from its template (gain: the spec's override first)."""
        return {"name": task.display_name, "type": task.type, "level": task.level, "priority": task.priority,
                "weight": task.weight, "gain": self.gains.get(task.type, task.gain), "template_index": index}

    def task(self, seg, roles, task: TaskTemplate, index, times, qs, arrays, robots) -> Task | OmittedTask:
        common = self.common_fields(task, index)
        if task.type in LEGGED_TASKS:
            return self.legged(task, common, robots)
        if task.type == "fixed_base" and self.world.bases:
            robots = [r for r in robots if r not in self.world.bases]
            if not robots:
                return OmittedTask(name=task.display_name, reason="every robot here has a floating base (its "
                                   "feet hold it: feet_contact)")
        if task.type in ("fixed_base", "joint_limits", "velocity_limits"):
            scale = ({r.name: r.velocity_scale for r in self.world.spec.robots}
                     if task.type == "velocity_limits" else None)
            return SystemTask(**common, robots=robots, velocity_scale=scale,
                              measured_inputs=["joint encoders"] if task.type != "fixed_base" else [])
        if task.type == "posture":
            return PostureTask(
                **common, robots=robots, measured_inputs=["joint encoders"],
                reference=PostureReference(kind="sampled", keys={r: f"posture__{r}" for r in robots},
                                           joints={r: self.world.robot_joint_names[r] for r in robots}),
                masked_joints={r.name: [j.joint for g in r.grippers for j in g.joints]
                               for r in self.world.spec.robots})
        return self.relative_pose(seg, roles, task, common, times, qs, arrays)

    def legged(self, task: TaskTemplate, common: dict, robots: list[str]) -> SystemTask | OmittedTask:
        """``feet_contact`` (each foot's sole frame held at its pose on the ground) and ``com_in_support``
        (the CoM over the soles' polygon shrunk by the planner's margin) of the floating-base robots; omitted
        when every robot has a fixed base. The targets are the graph's (:mod:`taskc.graph.balance`)."""
        floating = [r for r in robots if r in self.world.bases]
        if not floating:
            return OmittedTask(name=task.display_name,
                               reason="applies to legged (floating-base) robots; every robot here has a fixed base")
        sliding = [r for r in floating if balance_mode(self.world, r) == "sliding"]
        if sliding == floating:  # HPP's sliding stability: the soles move along the plan, no pose to hold
            return OmittedTask(name=task.display_name, reason=(
                f"`balance: sliding` ({', '.join(sliding)}): the feet slide along the plan, and the controller "
                "has no sliding-contact task (feet_contact holds each sole at one pose, com_in_support one polygon)"))
        floating = [r for r in floating if r not in sliding]
        world, q_init = self.world, self.world.initial_configuration()
        inputs = ["joint encoders", "base pose"]
        if task.type == "feet_contact":
            feet = [FootContact(robot=foot.robot, frame=foot.name.split("/", 1)[1],
                                placement=se3_to_xyzquat(foot_constraint(world, foot, q_init).target))
                    for foot in world.feet.values() if foot.robot in floating]
            return SystemTask(**common, robots=floating, measured_inputs=inputs, feet=feet)
        support = []
        for robot in floating:
            feet = [foot for foot in world.feet.values() if foot.robot == robot]
            vertices = support_polygon(world, feet, q_init)
            support.append(SupportPolygon(robot=robot, vertices=[[float(x), float(y)] for x, y in vertices],
                                          margin=CONTROL_SUPPORT_MARGIN))
        return SystemTask(**common, robots=floating, measured_inputs=inputs, support=support)

    def relative_pose(self, seg, roles, task: TaskTemplate, common, times, qs,
                      arrays) -> RelativePoseTask | OmittedTask:
        world = self.world
        if task.requires == "double_grasp" and roles.second_gripper is None:
            return OmittedTask(name=task.display_name,
                               reason="no object is held by two grippers along this segment")
        if roles.gripper is None:
            return OmittedTask(name=task.display_name, reason="the transition involves no grasp")
        kinematic = []  # the robot's own untagged grippers: their pose in its camera from its joints
        if task.relation == "object_in_gripper":
            frame_a, frame_b = roles.gripper, roles.object
            a_kind, b_kind = "robot", "measured"
            robot = self.robot_of_gripper(roles.gripper)
            needed = [(f"object `{roles.object}`", self.tags[roles.object]),
                      *self.gripper_features(robot, [roles.gripper])]
            kinematic = [roles.gripper] if self.through_chain(robot, roles.gripper) else []
        elif task.relation == "object_in_surface":
            frame_a, frame_b = roles.surface, roles.object
            a_kind, b_kind = "measured", "held"
            robot = self.robot_of_gripper(roles.gripper)
            # An environment surface is measured through any tag of the environment (one static
            # body): the spec does not say which obstacle carries the surface.
            carrier = world.surfaces[roles.surface].owner
            support = ((f"the environment (surface `{roles.surface}`)", self.tags[ENVIRONMENT])
                       if carrier is None else (f"object `{carrier}`", self.tags[carrier]))
            needed = [(f"object `{roles.object}`", self.tags[roles.object]), support]
        else:  # gripper_in_gripper
            frame_a, frame_b = roles.second_gripper, roles.gripper
            robot = self.robot_of_gripper(roles.gripper)
            a_kind = "robot" if self.robot_of_gripper(roles.second_gripper) == robot else "measured"
            b_kind = "robot"
            needed = self.gripper_features(robot, [roles.second_gripper, roles.gripper])
        decision = self.hand_change(task, roles) or self.decide_vision(task, robot, needed, times, qs)
        common = self.vision_gain(common, decision)
        if not decision.used and task.fallback.measure == "omit":
            return OmittedTask(name=task.display_name, reason=f"vision not used ({decision.reason}) and the "
                                                              "template's fallback is `omit`")
        prefix = f"task{common['template_index']}"
        key = f"{prefix}__T_a_b"
        ids_a, ids_b = world.frame_id(frame_a), world.frame_id(frame_b)
        series = np.empty((len(times), 7))
        planned = {side: np.empty((len(times), 7)) for side, k in (("a", a_kind), ("b", b_kind)) if k == "measured"}
        for k, q in enumerate(qs):
            world.forward(q)
            T_a, T_b = world.data.oMf[ids_a], world.data.oMf[ids_b]
            series[k] = se3_to_xyzquat(T_a.actInv(T_b))
            for side, rows in planned.items():
                rows[k] = se3_to_xyzquat(T_a if side == "a" else T_b)
        arrays[key] = series
        for side, rows in planned.items():
            arrays[f"{prefix}__planned_{side}"] = rows
        measured = ["joint encoders"]
        if decision.used:
            measured += [f"{t} pose in {decision.camera} (vision)" for t in decision.tags]
            measured += [f"{g} pose in {decision.camera} (kinematic chain: joint encoders)" for g in kinematic]
        elif task.relation == "object_in_gripper":
            measured.append(f"{roles.object} pose (state estimate)")
        elif task.relation == "object_in_surface":
            owner = "world model" if world.surfaces[roles.surface].owner is None else "state estimate"
            measured += [f"grasp of {roles.object} in {roles.gripper} (measured at segment start)",
                         f"{roles.surface} pose ({owner})"]
        grasp = None
        if b_kind == "held":
            world.forward(qs[0])
            T_g = world.data.oMf[world.grippers[roles.gripper].frame_id]
            grasp = se3_to_xyzquat(T_g.actInv(world.data.oMf[ids_b]))

        def planned_key(side: str, kind: str) -> str | None:
            return f"{prefix}__planned_{side}" if kind == "measured" else None

        if not decision.used and task.fallback.reference == "frozen_at_start":
            reference = FrozenPose(kind="frozen_at_start", key=key,
                                   description="T_a_b measured by the encoders when the segment starts")
        else:
            reference = SampledPose(kind="sampled", key=key)
        return RelativePoseTask(
            **common,
            orientation_weight=task.orientation_weight,
            relation=task.relation,
            robot=robot,
            frame_a=FrameRef(name=frame_a, kind=a_kind, planned_key=planned_key("a", a_kind)),
            frame_b=FrameRef(name=frame_b, kind=b_kind, planned_key=planned_key("b", b_kind),
                             gripper=roles.gripper if grasp is not None else None, T_gripper_b=grasp),
            measurement="vision" if decision.used else "kinematics",
            measured_inputs=measured,
            reference=reference,
            error=("log((measured T_a_b)^-1 T*_a_b(t)) (eq. 7)" if decision.used
                   else "log((T_a_b(q))^-1 T*_a_b(t)) (eq. 6)"),
            visual_servoing=decision,
        )

    def vision_gain(self, common: dict, decision: VisionDecision) -> dict:
        """The task's fields with the spec's visual-servoing gain (``controller.gains.visual_servoing``) when it
        runs on vision."""
        if decision.used and VISION_GAIN in self.gains:
            return {**common, "gain": self.gains[VISION_GAIN]}
        return common

    def gripper_features(self, robot: str, grippers: list[str]) -> list[tuple[str, list]]:
        """Tags to see for each gripper whose pose the camera of ``robot`` must measure.

        A gripper on the camera's own rigid body needs none: its pose in the camera frame is a
        calibration constant (eye-in-hand). Nor does a gripper of the camera's robot that carries no
        tag (:meth:`through_chain`). Any other gripper must show one of its tags (eq. 2).
        """
        camera = self.cameras.get(robot)
        if camera is None:
            return []
        frames = self.world.model.frames
        camera_joint = frames[camera.frame_id].parentJoint
        return [(f"gripper `{g}`", self.tags[g]) for g in grippers
                if frames[self.world.grippers[g].frame_id].parentJoint != camera_joint
                and not self.through_chain(robot, g)]

    def through_chain(self, robot: str, gripper: str) -> bool:
        """Whether the camera of ``robot`` gets ``gripper``'s pose from the robot's joints: the gripper is
        the robot's own, off the camera's rigid body, and carries no tag, so ``T_camera_gripper`` is the
        kinematic chain camera -> gripper at the encoders (a humanoid's head camera and its hands, as on
        Pyrene), and the task's measured value is ``T_camera_gripper(q)^-1 · T_camera_object`` (the object
        from the image)."""
        camera = self.cameras.get(robot)
        if camera is None or self.robot_of_gripper(gripper) != robot or self.tags.get(gripper):
            return False
        frames = self.world.model.frames
        return frames[self.world.grippers[gripper].frame_id].parentJoint != frames[camera.frame_id].parentJoint

    def hand_change(self, task: TaskTemplate, roles: Roles) -> VisionDecision | None:
        """No visual servoing on a change of hands when the template says so (``vision.hand_change``):
        a grasp or release of an object that another gripper of the same robot holds at segment start
        (the paper, Fig. 8: the box flip servoes the approaches, not the change of hand)."""
        if task.vision.hand_change or task.relation != "object_in_gripper" or not self.visual_servoing:
            return None
        robot = self.robot_of_gripper(roles.gripper)
        others = sorted(g for g, h in roles.held_start if g != roles.gripper and self.world.grippers[g].robot == robot
                        and self.world.handles[h].object == roles.object)
        if not others:
            return None
        return VisionDecision(task=task.display_name, used=False, camera=None, tags=[],
                              reason=f"a change of hands: `{roles.object}` is held by `{others[0]}` of the same "
                                     "robot, and the template does not servo a change of hands "
                                     "(vision.hand_change: false)")

    def decide_vision(self, task: TaskTemplate, robot: str, needed: list[tuple[str, list]],
                      times, qs) -> VisionDecision:
        """Whether ``task`` runs on vision: every (owner, tags) of ``needed`` must show one visible tag.

        The decision and its reason are recorded in the bundle.
        """
        base = {"task": task.display_name, "used": False, "camera": None, "tags": []}
        if not self.visual_servoing:
            return VisionDecision(**base, reason="visual servoing is disabled (controller.visual_servoing: false)")
        if not task.vision.use:
            return VisionDecision(**base, reason="the template does not use vision for this task")
        camera = self.cameras.get(robot)
        if camera is None:
            return VisionDecision(**base, reason=f"robot `{robot}` has no camera")
        if not needed:
            return VisionDecision(**base, reason="nothing the camera would measure: every frame is rigid with it")
        missing = [owner for owner, owner_tags in needed if not owner_tags]
        if missing:
            return VisionDecision(**base, reason=f"no visual feature (tag) on {' nor '.join(missing)}")
        features = [owner_tags for _, owner_tags in needed]
        report = self.checker(task.vision.min_tag_pixels).along(times, qs, camera, features)
        names = [t.name for f in features for t in f]
        base.update(camera=camera.name, tags=names, visibility=VisibilityReport(**report.to_dict()))
        if report.visible_fraction + 1e-9 >= task.vision.min_visible_fraction:
            return VisionDecision(**{**base, "used": True},
                                  reason=f"{', '.join(report.seen)} predicted visible from {camera.name} on "
                                         f"{report.visible_fraction:.0%} of the segment")
        return VisionDecision(**base, reason=f"{', '.join(names)} predicted visible on only "
                                             f"{report.visible_fraction:.0%} of the segment (needs "
                                             f"{task.vision.min_visible_fraction:.0%}); first at t = "
                                             f"{report.first_failure_t - times[0]:.2f} s: {report.first_failure}")


def file_sha256_or_empty(path: Path) -> str:
    """sha256 of the file at ``path`` (a spec, a URDF); ``""`` when it cannot be read."""
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return ""


def robot_descriptions(world: World) -> list[RobotDescription]:
    """What a runtime needs to rebuild each robot in PlaCo (URDF, base, grippers, camera, limits)."""
    from taskc.spec.resolve import resolve_path
    from taskc.world.build import se3_from_pose

    base_dir = world.spec_path.parent
    out = []
    for robot in world.spec.robots:
        urdf = resolve_path(robot.urdf, base_dir, robot.package_dirs, "URDF")
        camera = None
        if robot.camera is not None:
            c = robot.camera
            camera = CameraDescription(name=f"{robot.name}/{c.name}", link=c.link,
                                       placement=se3_to_xyzquat(se3_from_pose(c.pose)),
                                       intrinsics=CameraIntrinsics(**c.intrinsics.model_dump()),
                                       near=c.near, far=c.far, rate_hz=c.rate_hz)
        out.append(RobotDescription(
            name=robot.name,
            urdf=str(urdf),
            urdf_sha256=file_sha256_or_empty(urdf),
            spec_urdf=robot.urdf,
            base_pose=se3_to_xyzquat(se3_from_pose(robot.base_pose)),
            fixed_base=robot.base == "fixed",
            joints=world.robot_joint_names[robot.name],
            q_indices=[int(i) for i in world.robot_q[robot.name]],
            velocity_scale=robot.velocity_scale,
            grippers=[GripperDescription(name=f"{robot.name}/{g.name}", link=g.link,
                                         placement=se3_to_xyzquat(se3_from_pose(g.pose)),
                                         joints=[FingerJoint(**j.model_dump()) for j in g.joints])
                      for g in robot.grippers],
            camera=camera,
        ))
    return out


def _check_provenance(plan: Plan, world: World, graph, spec_sha256: str) -> None:
    """Refuse a plan made on another version of the spec (now ``spec_sha256``), or on another graph than ``graph``."""
    if plan.spec.sha256 != spec_sha256:
        raise CompileError(f"{world.spec_path} changed since the plan was made (sha256 {plan.spec.sha256[:12]} in "
                           f"the plan, {spec_sha256[:12]} now): plan again with `taskc plan`")
    if graph is not None and plan.graph_hash != graph.hash:
        raise CompileError(f"the plan was made on graph {plan.graph_hash[:12]}, the graph given is "
                           f"{graph.hash[:12]}: build it as the planner does (`build_graph(world)`, pruned, "
                           "default seed)")
    if list(plan.q_names) != list(world.q_names):
        raise CompileError(f"the plan's configuration layout ({len(plan.q_names)} names) does not match the "
                           f"world of {world.spec_path} ({len(world.q_names)}): was it planned on another spec?")


def _templates_for(world: World, templates: TemplateSet | str | Path | None) -> TemplateSet:
    if isinstance(templates, TemplateSet):
        return templates
    if templates is None:
        directory = world.spec.controller.templates
        if directory is not None and not Path(directory).is_absolute():
            directory = world.spec_path.parent / directory
        return load_templates(directory)
    return load_templates(templates)


def compile_bundle(plan: Plan | str | Path, graph=None, templates: TemplateSet | str | Path | None = None, *,
                   world: World | None = None) -> CompiledBundle:
    """Compile ``plan`` (a :class:`~taskc.plan.artifact.Plan` or the path of a plan file) into a bundle.

    ``graph`` is the :class:`~taskc.graph.ConstraintGraph` the plan was made on (roles
    come from its states; without it they are read from the plan's geometry);
    ``templates`` a :class:`TemplateSet`, a template directory, or ``None`` for the
    spec's ``controller.templates`` (else the built-in ones). ``world`` defaults to
    ``graph.world``, else to the world of the plan's spec (found from the plan file).
    """
    started = time.perf_counter()
    spec_path = None
    if not isinstance(plan, Plan):
        plan_path = Path(plan)
        plan = read_plan(plan_path)
        spec_path = resolve_spec(plan, plan_path)
    if world is None:
        world = getattr(graph, "world", None)
    if world is None:
        if spec_path is None:
            raise CompileError("an in-memory plan does not say where its spec is: pass world= or graph=")
        from taskc.world import build_world

        world = build_world(spec_path)
    spec_sha256 = file_sha256_or_empty(Path(world.spec_path))
    _check_provenance(plan, world, graph, spec_sha256)
    if not plan.segments:
        raise CompileError("the plan has no segment")
    templates = _templates_for(world, templates)
    compiler = _Compiler(world, templates, graph, world.spec.controller.visual_servoing)
    segments, arrays = [], {}
    for plan_segment in plan.segments:
        if len(plan_segment.times) < 2:
            raise CompileError(f"plan segment {plan_segment.index} ({plan_segment.transition}) has a single "
                               "sample: nothing to track")
        data_file = f"segments/{plan_segment.index:03d}.npz"
        segment, segment_arrays = compiler.segment(SegmentPath.of(plan_segment), data_file)
        segments.append(segment)
        arrays[data_file] = segment_arrays
    manifest = BundleManifest(
        generator="taskc.control.compile_bundle",
        spec=BundleSpecRef(path=str(world.spec_path), sha256=spec_sha256, name=world.spec.name),
        plan=BundlePlanRef(sha256=plan.content_sha256(), seed=plan.seed, graph_hash=plan.graph_hash,
                           spec_sha256=plan.spec.sha256),
        control=ControlSettings(rate_hz=compiler.rate, dt=1.0 / compiler.rate,
                                visual_servoing=world.spec.controller.visual_servoing,
                                priorities={"1": "hard", "2": "scaled (or hard)", "3": "soft (weighted)"}),
        q_names=list(world.q_names),
        robots=robot_descriptions(world),
        objects=[ObjectDescription(name=o.name, q_slice=(o.q_slice.start, o.q_slice.stop),
                                   tags=[TagDescription(id=t.id, size=t.size) for t in world.spec.objects[i].tags])
                 for i, o in enumerate(world.objects.values())],
        surfaces={name: SurfaceDescription(
            owner=s.owner, placement=se3_to_xyzquat(world.model.frames[s.frame_id].placement),
            parent=world.model.frames[world.model.frames[s.frame_id].parentFrame].name)
            for name, s in world.surfaces.items()},
        templates={kind: str(path) for kind, path in templates.sources.items()},
        duration_s=float(sum(s.duration_s for s in segments)),
        segments=segments,
        files={},
    )
    manifest = manifest.model_copy(update={"compile_time_s": round(time.perf_counter() - started, 4)})
    return CompiledBundle(manifest, arrays)
