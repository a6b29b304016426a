"""Instantiate a bundle segment's task stack in PlaCo and step it at the control rate.

The robot is rebuilt from its URDF alone (the runtime needs the bundle and the
spec's models, not the planner). PlaCo cannot load taskc's world model, so the
URDF text (``urdf_content``) is extended with massless virtual links:

* ``<robot>/<gripper>`` and ``<robot>/<camera>`` on their links, at the spec's placements;
* ``measured/<name>`` on the root link for every object, contact surface and foreign
  gripper: moved every tick (``model.frames[id].placement``) to the measured pose (on a
  floating base, re-hung on the universe, so that a moving base does not carry them);
* ``held/<gripper>/<object>`` on each gripper's link: placed at segment start at the
  measured grasp (object in gripper), so the held object's frame follows the hand.

A measured object that the robot itself holds in another of its grippers at segment start (a
legged robot's change of hands: ``held`` of :class:`SegmentStack`) is that gripper's held
frame, not a measured one: a measured frame stays put in the world while the QP moves the
torso, which carries the holding hand and the object with it; the other hand then chased
the box, the torso and the CoM drifted (10 cm back in the TALOS handover) until the CoM
constraint was infeasible.

Visual and collision elements are dropped (no collision avoidance in the stack; meshes
need not resolve). The floating base PlaCo always prepends is set to the robot's base
pose and masked (``fixed_base``), so PlaCo's world frame is taskc's world frame. A legged
robot's base is not masked: its feet are hard frame tasks (at their placements on the
ground, as measured at segment start) and its CoM is held over their support polygon (moved
with them at segment start when the soles slid) (``feet_contact``,
``com_in_support``), so the base moves as the legs do.

Level mapping: system tasks switch solver constraints (``mask_fbase``,
``enable_joint_limits``, ``enable_velocity_limits``; ``add_frame_task`` per foot and
``add_com_polygon_constraint`` for a legged robot); relative poses are
``add_relative_frame_task`` and the posture ``add_joints_task``, each configured with
the bundle's priority (``hard`` / ``scaled`` / ``soft``) and weight.

Gains: ``solver.solve(True)`` closes a task's error in one tick. A task with gain
``k`` (1/s) is given the target ``T*(t+dt) · exp((1 - k·dt) · log(T*(t)^-1 · T))``
(joints: ``q*(t+dt) + (1 - k·dt)(q - q*(t))``): the reference's motion is fed forward and
the error decays at rate ``k``.

Singularities: a relative task is linearized by PlaCo as ``A·Δq = b`` (``b``: the step to the
target, position in ``frame_a`` and ``log3(R* R^T)``); a scaled task makes it an equality,
``A·Δq = s·b``. Near a singular arm (the box flip's hand change at a stretched elbow, smallest
singular value of ``A`` 0.005-0.03) the part of ``b`` along the weak direction ``u`` needs
``(u·b)/σ`` of joint motion: the QP ran the arm at its velocity limits along the weak joint
direction, a first-order step that moved the hand off by second-order terms, tick after tick,
with ``s`` near zero (trial 2: from 14.8 mm to 730 mm in 1.5 s). On a fixed base each tick's
step is therefore filtered first, ``b' = U diag(σ⁴/(σ⁴ + λ⁴)) Uᵀ b`` (``A = U Σ Vᵀ``, λ =
:data:`SINGULAR_DAMPING`), and the target is set to the current pose moved by ``b'``: the damped
least-squares step ``Δq = V diag(σ/(σ² + μ²)) Uᵀ b`` with a damping ``μ² = λ⁴/σ²`` that grows as σ
falls, whose joint motion along a weak direction is at most ``0.57 |u·b| / λ`` (at σ = 1.3 λ).
Away from singularities the step is unchanged to within ``(λ/σ)⁴`` (0.2 % at σ = 0.25, 2 % at
0.135 where the plain ``λ²`` damping took 12 %); near one the error along the weak direction
closes more slowly as the arm moves out.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
import placo

from taskc.control.bundle import (
    BundleManifest,
    BundleSegment,
    FrameRef,
    PostureTask,
    RelativePoseTask,
    SegmentData,
    SystemTask,
    Task,
)
from taskc.control.compiler import xyzquat_to_se3
from taskc.errors import ArtifactError

#: Joint limits are widened by this much (rad or m) in PlaCo. Plans run along joint limits
#: (time-optimal timing, projections clamp onto them); with a limit met exactly, PlaCo's
#: hard limit constraint and a scaled task become nearly infeasible (scale ~1e-5).
LIMIT_SLACK = 1e-6

#: λ (m, rad) of the damped step of a relative-pose task (module docstring, Singularities): the step
#: along a direction of singular value σ is scaled by σ⁴/(σ⁴ + λ⁴).
SINGULAR_DAMPING = 0.05

#: Weight of a legged robot's CoM constraint on the ticks it is made soft (:meth:`SegmentStack._solve`).
SOFT_COM_WEIGHT = 1e3


def _origin(element, T: pin.SE3) -> None:
    rpy = pin.rpy.matrixToRpy(T.rotation)
    ET.SubElement(element, "origin", xyz=" ".join(f"{x:.17g}" for x in T.translation),
                  rpy=" ".join(f"{x:.17g}" for x in rpy))


def _add_link(root, name: str, parent: str, T: pin.SE3) -> None:
    link = ET.SubElement(root, "link", name=name)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "mass", value="1e-9")
    ET.SubElement(inertial, "inertia", ixx="1e-12", iyy="1e-12", izz="1e-12", ixy="0", ixz="0", iyz="0")
    joint = ET.SubElement(root, "joint", name=f"{name}__joint", type="fixed")
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=name)
    _origin(joint, T)


@dataclass
class PlacoRobot:
    """One robot of a bundle in PlaCo, with taskc's virtual frames."""

    name: str
    wrapper: placo.RobotWrapper
    root_link: str
    base: pin.SE3
    joints: list[str]
    finger_joints: list[str]
    gripper_links: dict[str, str]  # gripper -> parent link
    frame_ids: dict[str, int] = field(default_factory=dict)

    def set_joints(self, values: dict[str, float]) -> None:
        for joint, value in values.items():
            self.wrapper.set_joint(joint, float(value))
        self.wrapper.update_kinematics()

    def joint_values(self) -> np.ndarray:
        return np.array([self.wrapper.get_joint(j) for j in self.joints])

    def world_pose(self, frame: str) -> pin.SE3:
        return pin.SE3(self.wrapper.get_T_world_frame(frame))

    def place_measured(self, frame: str, T_world: pin.SE3) -> None:
        """Move the virtual frame ``frame`` to world pose ``T_world`` (a child of the root link, or, on a
        floating base, of the universe: :func:`build_placo_robot`)."""
        placed = self.wrapper.model.frames[self.frame_ids[frame]]
        if placed.parentJoint == 0:
            placed.placement = T_world
        else:
            placed.placement = self.world_pose(self.root_link).actInv(T_world)

    def place_held(self, frame: str, T_link_frame: pin.SE3) -> None:
        self.wrapper.model.frames[self.frame_ids[frame]].placement = T_link_frame


def build_placo_robot(manifest: BundleManifest, robot_name: str) -> PlacoRobot:
    """A :class:`PlacoRobot` from the bundle manifest's description of ``robot_name``."""
    desc = manifest.robot(robot_name)
    try:
        root = ET.parse(desc.urdf).getroot()
    except (OSError, ET.ParseError) as error:
        raise ArtifactError(f"robot `{robot_name}`: cannot read its URDF {desc.urdf} ({error})") from None
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    children = {j.find("child").get("link") for j in root.findall("joint")}
    roots = [link.get("name") for link in root.findall("link") if link.get("name") not in children]
    root_link = roots[0]
    virtual: list[tuple[str, str, pin.SE3]] = []
    gripper_links = {}
    for gripper in desc.grippers:
        virtual.append((gripper.name, gripper.link, xyzquat_to_se3(gripper.placement)))
        gripper_links[gripper.name] = gripper.link
    if desc.camera is not None:
        virtual.append((desc.camera.name, desc.camera.link, xyzquat_to_se3(desc.camera.placement)))
    measured = [o.name for o in manifest.objects] + list(manifest.surfaces)
    measured += [g.name for r in manifest.robots if r.name != robot_name for g in r.grippers]
    for name in measured:
        virtual.append((f"measured/{name}", root_link, pin.SE3.Identity()))
    for gripper in desc.grippers:
        for obj in manifest.objects:
            virtual.append((f"held/{gripper.name}/{obj.name}", gripper.link, pin.SE3.Identity()))
    for name, parent, T in virtual:
        _add_link(root, name, parent, T)
    text = ET.tostring(root, encoding="unicode")
    wrapper = placo.RobotWrapper(desc.urdf, 0, text)
    base = xyzquat_to_se3(desc.base_pose)
    wrapper.set_T_world_fbase(base.homogeneous)
    fingers = [j.joint for g in desc.grippers for j in g.joints]
    robot = PlacoRobot(robot_name, wrapper, root_link, base, list(desc.joints), fingers, gripper_links)
    for name, _, _ in virtual:
        robot.frame_ids[name] = wrapper.model.getFrameId(name)
    if not desc.fixed_base:  # measured frames stay where they are measured when the base moves
        for name in measured:
            frame = wrapper.model.frames[robot.frame_ids[f"measured/{name}"]]
            frame.parentJoint, frame.parentFrame = 0, 0
    _set_limits(wrapper, robot.joints, float(desc.velocity_scale))
    wrapper.update_kinematics()
    return robot


def _set_limits(wrapper: placo.RobotWrapper, joints: list[str], scale: float) -> None:
    """Joint limits widened by :data:`LIMIT_SLACK`; velocity limits scaled by ``velocity_scale``."""
    for joint in joints:
        lower, upper = wrapper.get_joint_limits(joint)
        wrapper.set_joint_limits(joint, float(lower) - LIMIT_SLACK, float(upper) + LIMIT_SLACK)
    if scale != 1.0:
        for joint in joints:
            joint_id = wrapper.model.getJointId(joint)
            v_index = wrapper.model.idx_vs[joint_id]
            wrapper.set_velocity_limit(joint, float(wrapper.model.velocityLimit[v_index]) * scale)


def _planar(T: pin.SE3) -> pin.SE3:
    """``T`` reduced to its ground-plane part: x, y and the yaw of its x axis."""
    yaw = float(np.arctan2(T.rotation[1, 0], T.rotation[0, 0]))
    return pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, yaw), np.array([T.translation[0], T.translation[1], 0.0]))


def pose_error(T_current: pin.SE3, T_reference: pin.SE3) -> tuple[float, float]:
    """Norms of the position (m) and orientation (rad) parts of ``log6(T_current^-1 T_reference)``."""
    error = pin.log6(T_current.actInv(T_reference)).vector
    return float(np.linalg.norm(error[:3])), float(np.linalg.norm(error[3:]))


def _decay(gain: float | None, dt: float) -> float:
    """Fraction of the error left after one tick (0: dead-beat)."""
    if gain is None:
        return 0.0
    return float(min(1.0, max(0.0, 1.0 - gain * dt)))


@dataclass
class _RelativeTask:
    entry: RelativePoseTask
    task: object  # placo.RelativeFrameTask
    frame_a: str
    frame_b: str
    reference: np.ndarray  # (N, 7)
    frozen: bool
    frozen_value: pin.SE3 | None = None
    #: the robot's own gripper holding the measured object ``frame_b`` (PlaCo's frame is then held by it)
    carrier: str | None = None
    #: the error the last step measured (position, orientation norms of ``log6(T^-1 T_ref)``): the pose of
    #: ``frame_b`` in ``frame_a`` at ``t[k]`` against the reference at ``t[k]`` (the frozen value if frozen;
    #: the final reference when holding past the segment's end)
    error: tuple[float, float] | None = None
    #: the last step's target before the singularity filter (``T*_a_b`` for ``t[k+1]``)
    target: pin.SE3 | None = None


@dataclass
class _CarryTask:
    """A hand change's other half, on the robot holding the object: its held frame ``frame_b`` (the object at
    its grasp as measured each tick) relative to ``frame_a``, the receiving gripper as a measured frame
    placed each tick where the receiving robot's stack aims it (:meth:`SegmentStack.carry`)."""

    task: object  # placo.RelativeFrameTask
    gripper: str  # the holding gripper
    object: str
    frame_a: str
    frame_b: str
    placement: tuple[pin.SE3, pin.SE3] | None = None  # (T_world_receiver, T*_a_b) for this tick


class SegmentStack:
    """The PlaCo stack of one bundle segment for one robot.

    ``measured_q`` (the world configuration from the state estimate: objects from
    vision or the estimator, other robots from their encoders) is given at every
    :meth:`step`; the robot's own joints are PlaCo's state, or are overwritten by
    ``encoders`` when given (closed loop on the joints).
    """

    def __init__(self, robot: PlacoRobot, segment: BundleSegment, data: SegmentData, manifest: BundleManifest,
                 held: dict[str, str] | None = None):
        self.robot = robot
        #: objects this robot holds at segment start -> the gripper holding them (a legged robot's hand change)
        self.held = dict(held or {})
        self.segment = segment
        self.data = data
        self.times = data.t
        self.solver = placo.KinematicsSolver(robot.wrapper)
        self.solver.mask_fbase(False)
        self.solver.enable_joint_limits(False)
        self.solver.enable_velocity_limits(False)
        self.relative: list[_RelativeTask] = []
        self.balance: list = []  # a legged robot's foot tasks and CoM constraint (PlaCo objects, kept alive)
        self.feet: list[tuple[str, object, pin.SE3]] = []  # (sole frame, its placo.FrameTask, its placement)
        self.support: tuple[object, list[np.ndarray]] | None = None  # CoM constraint, planned polygon (clockwise)
        self.soft_ticks = 0  # ticks solved with the CoM constraint soft (:meth:`_solve`)
        self.posture = None
        self.posture_gain = None
        self.posture_ref = None
        #: measured frame -> its planned world poses (N x 7), to predict it one tick ahead
        self.measured_frames: dict[str, np.ndarray | None] = {}
        #: the bundle tasks instantiated for this robot, in stack order
        self.tasks: list[Task] = []
        for joint in robot.finger_joints:
            self.solver.mask_dof(joint)
        for entry in segment.tasks:
            self._add(entry)
        self.has_scaled = any(t.priority == "scaled" for t in self.tasks)
        self.carried: _CarryTask | None = None
        #: velocity columns of the joints the QP moves (a fixed base, fingers masked): the damped step's
        fixed = any(isinstance(t, SystemTask) and t.type == "fixed_base" for t in self.tasks)
        model = robot.wrapper.model
        self.columns = [int(model.idx_vs[model.getJointId(j)]) for j in robot.joints
                        if j not in robot.finger_joints] if fixed else None

    # ---------------------------------------------------------------- building

    def _add(self, entry: Task) -> None:
        name = self.robot.name
        if isinstance(entry, SystemTask):
            if name not in entry.robots:
                return
            if entry.type == "fixed_base":
                self.solver.mask_fbase(True)
            elif entry.type == "joint_limits":
                self.solver.enable_joint_limits(True)
            elif entry.type == "velocity_limits":
                self.solver.enable_velocity_limits(True)
            else:
                self._add_balance(entry)
        elif isinstance(entry, PostureTask):
            if name not in entry.robots:
                return
            task = self.solver.add_joints_task()
            joints = entry.reference.joints[name]
            self.posture_ref = self.data.array(entry.reference.keys[name])
            masked = set(entry.masked_joints.get(name, []))
            self.posture_columns = [(i, j) for i, j in enumerate(joints) if j not in masked]
            task.set_joints({j: float(self.posture_ref[0, i]) for i, j in self.posture_columns})
            task.configure(entry.name, entry.priority, float(entry.weight))
            self.posture, self.posture_gain = task, entry.gain
        else:
            if entry.robot != name:
                return
            frame_a = self._frame(entry.frame_a)
            carrier = self.held.get(entry.frame_b.name) if entry.frame_b.kind == "measured" else None
            frame_b = f"held/{carrier}/{entry.frame_b.name}" if carrier else self._frame(entry.frame_b)
            reference = self.data.array(entry.reference.key)
            task = self.solver.add_relative_frame_task(frame_a, frame_b, xyzquat_to_se3(reference[0]).homogeneous)
            task.configure(entry.name, entry.priority, float(entry.weight), float(entry.orientation_weight))
            self.relative.append(_RelativeTask(entry, task, frame_a, frame_b, reference,
                                               entry.reference.kind == "frozen_at_start", carrier=carrier))
        self.tasks.append(entry)

    def _add_balance(self, entry: SystemTask) -> None:
        """A legged robot's level 1: a hard frame task per foot at its world placement (``feet_contact``);
        PlaCo's CoM polygon constraint, hard, on the support polygon and margin (``com_in_support``)."""
        name = self.robot.name
        for foot in entry.feet or []:
            if foot.robot == name:
                task = self.solver.add_frame_task(foot.frame, xyzquat_to_se3(foot.placement).homogeneous)
                task.configure(f"{entry.name}:{foot.frame}", "hard", 1.0, 1.0)
                self.balance.append(task)
                self.feet.append((foot.frame, task, xyzquat_to_se3(foot.placement)))
        for support in entry.support or []:
            if support.robot == name:
                vertices = [np.asarray(v, dtype=float) for v in reversed(support.vertices)]  # PlaCo: clockwise
                constraint = self.solver.add_com_polygon_constraint(vertices, float(support.margin))
                constraint.configure(entry.name, "hard", 1.0)
                self.balance.append(constraint)
                self.support = (constraint, vertices)

    def _frame(self, ref: FrameRef) -> str:
        """The PlaCo frame standing for ``ref``: the robot's own, a measured or a held virtual frame."""
        if ref.kind == "robot":
            return ref.name
        if ref.kind == "measured":
            self.measured_frames[ref.name] = self.data.array(ref.planned_key) if ref.planned_key else None
            return f"measured/{ref.name}"
        return f"held/{ref.gripper}/{ref.name}"

    # ---------------------------------------------------------------- running

    def _measure(self, measured_q: np.ndarray, world_pose_of, k: int | None = None) -> None:
        """Place the measured frames; with ``k``, predicted at ``t[k+1]`` by the plan's motion over the tick.

        A measurement made at ``t[k]`` drives the robot until ``t[k+1]``: a frame that moves
        along the plan (an object carried by another robot) is moved forward by its planned
        displacement, ``T(t[k+1]) = T_measured(t[k]) · T*(t[k])^-1 · T*(t[k+1])``, so the
        controller does not lag it by one tick.
        """
        for name, planned in self.measured_frames.items():
            T = world_pose_of(name, measured_q)
            if k is not None and planned is not None and k + 1 < len(planned):
                T = T * xyzquat_to_se3(planned[k]).actInv(xyzquat_to_se3(planned[k + 1]))
            self.robot.place_measured(f"measured/{name}", T)

    def _place_held(self, rel: _RelativeTask, measured_q: np.ndarray, world_pose_of) -> None:
        """Put the held frame of ``rel`` at the measured grasp ``T_gripper_object`` (from ``measured_q``)."""
        gripper, obj = rel.carrier or rel.entry.frame_b.gripper, rel.entry.frame_b.name
        T_gripper_object = world_pose_of(gripper, measured_q).actInv(world_pose_of(obj, measured_q))
        self.robot.place_held(rel.frame_b, self._link_to_frame(gripper) * T_gripper_object)

    def start(self, measured_q: np.ndarray, world_pose_of) -> None:
        """Segment entry: place held frames at the measured grasp, freeze frozen references."""
        self._measure(measured_q, world_pose_of)
        for rel in self.relative:
            if rel.entry.frame_b.kind == "held" or rel.carrier:
                self._place_held(rel, measured_q, world_pose_of)
        self._place_carried(measured_q, world_pose_of)
        self.robot.wrapper.update_kinematics()
        for rel in self.relative:
            current = pin.SE3(self.robot.wrapper.get_T_a_b(rel.frame_a, rel.frame_b))
            if rel.frozen:
                rel.frozen_value = current
            rel.error = pose_error(current, rel.frozen_value if rel.frozen else xyzquat_to_se3(rel.reference[0]))
        for frame, task, _ in self.feet:
            # held where they stand: the bundle's placement, up to what the soles settled or slid since
            # (a hard task on a millimetre's error would be closed in one tick, beyond the velocity limits)
            task.T_world_frame = self.robot.wrapper.get_T_world_frame(frame)
        if self.support is not None and self.feet:
            self._move_support()

    def _move_support(self) -> None:
        """The support polygon moved with the feet: by the planar motion (x, y, yaw) of the first foot from
        its placement to where it stands now (the same for every foot unless they slid apart)."""
        frame, _, planned = self.feet[0]
        now = pin.SE3(self.robot.wrapper.get_T_world_frame(frame))
        delta = _planar(now) * _planar(planned).inverse()
        constraint, vertices = self.support
        constraint.polygon = [delta.act(np.array([v[0], v[1], 0.0]))[:2] for v in vertices]

    def refresh_held(self, measured_q: np.ndarray, world_pose_of) -> None:
        """Visual servoing on a held object (put/lift on vision, eq. 7): the grasp is re-measured every tick.

        A kinematic task keeps the grasp measured at segment start (:meth:`start`).
        """
        for rel in self.relative:
            if (rel.entry.frame_b.kind == "held" or rel.carrier) and rel.entry.measurement == "vision":
                self._place_held(rel, measured_q, world_pose_of)
        self._place_carried(measured_q, world_pose_of)

    def _place_carried(self, measured_q: np.ndarray, world_pose_of) -> None:
        """The carried object's held frame at its grasp as measured now, every tick: the receiving robot's task
        sees the object in ``measured_q``; a grasp estimate of its own (the one at segment start) would differ
        by the estimate's refinements, and two arms regulating one relative pose seen two ways drift together
        at the gain times the difference."""
        carried = self.carried
        if carried is None:
            return
        T_world_gripper = world_pose_of(carried.gripper, measured_q)
        T_gripper_object = T_world_gripper.actInv(world_pose_of(carried.object, measured_q))
        self.robot.place_held(carried.frame_b, self._link_to_frame(carried.gripper) * T_gripper_object)

    def _link_to_frame(self, gripper: str) -> pin.SE3:
        frame_id = self.robot.wrapper.model.getFrameId(gripper)
        return pin.SE3(self.robot.wrapper.model.frames[frame_id].placement)

    def step(self, k: int, measured_q: np.ndarray, world_pose_of, encoders: dict | None = None,
             hold: bool = False) -> None:
        """One control tick from ``t[k]`` to ``t[k+1]`` (``hold``: past the segment's end, the measured frames
        are not predicted along the plan)."""
        if encoders is not None:
            self.robot.set_joints(encoders)
        dt = float(self.times[k + 1] - self.times[k])
        if dt <= 0:
            return
        # A segment's last tick is shortened to end on time; with hard foot tasks (closed in one tick)
        # the velocity limits over a 0.1 ms tick would forbid closing even a micrometre of foot error.
        self.solver.dt = max(dt, float(self.times[1] - self.times[0])) if self.feet else dt
        # The error is measured now (t[k]); the target is set for t[k+1] with the measured frames predicted there.
        self._measure(measured_q, world_pose_of)
        self.robot.wrapper.update_kinematics()
        currents = [pin.SE3(self.robot.wrapper.get_T_a_b(rel.frame_a, rel.frame_b)) for rel in self.relative]
        self._measure(measured_q, world_pose_of, None if hold else k)
        self.robot.wrapper.update_kinematics()
        for rel, current in zip(self.relative, currents, strict=False):
            if rel.frozen:
                target = rel.frozen_value
                rel.error = pose_error(current, target)
            else:
                now, nxt = xyzquat_to_se3(rel.reference[k]), xyzquat_to_se3(rel.reference[k + 1])
                rel.error = pose_error(current, nxt if hold else now)  # holding: the final reference
                left = _decay(rel.entry.gain, dt)
                target = nxt * pin.exp6(left * pin.log6(now.actInv(current)).vector) if left > 0 else nxt
            rel.target = target
            rel.task.T_a_b = target.homogeneous
            if self.columns is not None:
                self._damp(rel.task, rel.frame_a, rel.frame_b)
        self._carry_step()
        if self.posture is not None:
            left = _decay(self.posture_gain, dt)
            targets = {}
            for i, joint in self.posture_columns:
                current = self.robot.wrapper.get_joint(joint)
                targets[joint] = float(self.posture_ref[k + 1, i] + left * (current - self.posture_ref[k, i]))
            self.posture.set_joints(targets)
        self._solve()
        self.robot.wrapper.update_kinematics()

    def add_carry(self, entry: RelativePoseTask, gripper: str) -> None:
        """Take a share of the receiving robot's relative task ``entry`` (its ``frame_b``, a measured object,
        is held by this robot's ``gripper``): the object, carried by this arm, is brought to where the
        receiving gripper needs it (:meth:`carry`). Same priority and weights as ``entry``."""
        receiver, obj = entry.frame_a.name, entry.frame_b.name
        frame_a, frame_b = f"measured/{receiver}", f"held/{gripper}/{obj}"
        task = self.solver.add_relative_frame_task(frame_a, frame_b, np.eye(4))
        task.configure(f"{entry.name}:carry", entry.priority, float(entry.weight), float(entry.orientation_weight))
        self.carried = _CarryTask(task, gripper, obj, frame_a, frame_b)

    def carry(self, T_world_receiver: pin.SE3, target: pin.SE3) -> None:
        """This tick's receiving gripper (where its own stack aims it: the object at its damped target) and the
        full target ``T*_a_b``: this robot moves the object by what the damping left out."""
        self.carried.placement = (T_world_receiver, target)

    def _carry_step(self) -> None:
        """Set the carry task's target (:meth:`carry`), damped like a relative task; without a placement this
        tick (none given) the task holds the object where it is relative to the receiving gripper."""
        carried = self.carried
        if carried is None:
            return
        if carried.placement is not None:
            T_world_receiver, target = carried.placement
            self.robot.place_measured(carried.frame_a, T_world_receiver)
            self.robot.wrapper.update_kinematics()
        else:
            target = pin.SE3(self.robot.wrapper.get_T_a_b(carried.frame_a, carried.frame_b))
        carried.task.T_a_b = target.homogeneous
        if self.columns is not None:
            self._damp(carried.task, carried.frame_a, carried.frame_b)
        carried.placement = None

    def _damp(self, task, frame_a: str, frame_b: str) -> None:
        """Replace ``task``'s target by the current ``T_frame_a_frame_b`` moved by the damped step ``b'``
        (module docstring, Singularities), from PlaCo's own ``A`` and ``b`` at the current joints and
        frames."""
        position, orientation = task.position(), task.orientation()
        position.update()
        orientation.update()
        A = np.vstack([position.A, orientation.A])[:, self.columns]
        b = np.concatenate([position.b, orientation.b])
        U, sigma, _ = np.linalg.svd(A, full_matrices=False)
        step = U @ (sigma**4 / (sigma**4 + SINGULAR_DAMPING**4) * (U.T @ b))
        current = pin.SE3(self.robot.wrapper.get_T_a_b(frame_a, frame_b))
        task.T_a_b = pin.SE3(pin.exp3(step[3:]) @ current.rotation, current.translation + step[:3]).homogeneous

    def _solve(self) -> None:
        """One QP. A legged robot's CoM constraint is hard; when the measured state already lies outside it
        (the real robot is not the model: a CoM a few millimetres past the margin must come back within one
        tick, against the velocity limits and the feet), the QP is infeasible: that tick is solved again
        with the CoM constraint soft (weight :data:`SOFT_COM_WEIGHT`) and counted in :attr:`soft_ticks`."""
        try:
            self.solver.solve(True)
        except RuntimeError:
            if self.support is None:
                raise
            constraint = self.support[0]
            constraint.configure(constraint.name, "soft", SOFT_COM_WEIGHT)
            try:
                self.solver.solve(True)
            finally:
                constraint.configure(constraint.name, "hard", 1.0)
            self.soft_ticks += 1

    def errors(self) -> dict[str, tuple[float, float]]:
        """Each relative task's error to its reference: norms of the position (m) and orientation (rad)
        parts of ``log6(T_a_b^-1 T*_ref)``, with ``T_a_b`` measured at the last :meth:`step`'s tick ``t[k]``
        and ``T*_ref`` the segment's reference at ``t[k]`` (the frozen value of a frozen task, the final reference
        past the segment's end); before
        any step, at :meth:`start` against the reference's first pose.

        This is what the supervisor's settle and error-bound checks compare with their tolerances. It is
        not PlaCo's task error, which is measured against the tick's decayed target ``T*_{k+1}``: one
        tick's step, ``1 - exp(-gain dt)`` of the error (4 % at 20/s and 2 ms), with which a servoed
        grasp 25 cm off read 1 cm and ended its settle phase at once.
        """
        return {rel.entry.name: rel.error for rel in self.relative}

    def relative_poses(self) -> dict[str, tuple[pin.SE3, pin.SE3]]:
        """Each relative task's ``(T_a_b now, T*_a_b target)`` at the robot's current joints."""
        return {rel.entry.name: (pin.SE3(self.robot.wrapper.get_T_a_b(rel.frame_a, rel.frame_b)),
                                 pin.SE3(rel.task.T_a_b))
                for rel in self.relative}


__all__ = ["PlacoRobot", "SegmentStack", "build_placo_robot"]
