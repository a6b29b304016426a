"""Checks of a spec that need the whole document, the file system or the URDFs.

They run on a :class:`~taskc.spec.models.Spec` that passed the model validation.
The model's field names are the YAML keys, so a path into the model is also a
path into the document and every issue gets the position of what it is about.

One side effect: a non-unit quaternion is normalized in place (with a warning).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from pydantic import BaseModel

from taskc.errors import SpecIssue
from taskc.spec.expand import import_object_srdfs, split_multi_polygon_surfaces
from taskc.spec.models import Pose, Spec
from taskc.spec.polygons import polygon_problem
from taskc.spec.reach import chain_reach
from taskc.spec.report import Report, resolve_reported
from taskc.spec.resolve import mesh_package_dirs, resolve_urdf_mesh
from taskc.spec.rule_checks import check_object_grippers, check_state_rules, compile_pattern
from taskc.spec.rules import grasp_decisions, gripper_names, handle_names
from taskc.spec.suggest import did_you_mean
from taskc.spec.urdf_info import UrdfInfo, UrdfParseError, read_urdf
from taskc.spec.yamlsource import DocPath, SourceMap, dotted

#: How far from 1 a quaternion's norm may be before it is normalized with a warning.
QUATERNION_TOLERANCE = 1e-6
#: Joint values may exceed URDF limits by this much (rounding in hand-written YAML).
LIMIT_TOLERANCE = 1e-6


def crosscheck(spec: Spec, base_dir: Path, source_map: SourceMap, file: str) -> list[SpecIssue]:
    """Every cross-check issue of ``spec`` (errors and warnings), ordered by position."""
    report = Report(file, source_map)
    import_object_srdfs(spec, base_dir, report)
    split_multi_polygon_surfaces(spec, report)
    check_unique_names(spec, report)
    urdfs = check_robot_models(spec, base_dir, report)
    check_geometry_files(spec, base_dir, report)
    check_polygons(spec, report)
    normalize_quaternions(spec, report)
    check_task(spec, urdfs, report)
    check_placement_margins(spec, report)
    if check_grasp_rules(spec, report):
        decisions = grasp_decisions(spec)
        check_handles_graspable(spec, decisions, report)
        check_reach(spec, urdfs, decisions, report)
    check_tags(spec, report)
    check_transition_weights(spec, report)
    check_object_grippers(spec, report)
    check_state_rules(spec, report)
    return sorted(report.issues, key=lambda i: (i.line or 0, i.column or 0))


# --------------------------------------------------------------------------- names


def _check_unique(items: list, base: DocPath, what: str, report: Report) -> None:
    first: dict[str, int] = {}
    for index, item in enumerate(items):
        if item.name in first:
            report.error(base + (index, "name"), f"duplicate {what} name `{item.name}`",
                         f"{what} {first[item.name]} already has this name; names must be unique")
        else:
            first[item.name] = index


def check_unique_names(spec: Spec, report: Report) -> None:
    """Robots, objects and obstacles share one namespace; grippers, handles, surfaces are per owner."""
    bodies: dict[str, DocPath] = {}
    entries = [(("robots", i), r.name) for i, r in enumerate(spec.robots)]
    entries += [(("objects", i), o.name) for i, o in enumerate(spec.objects)]
    entries += [(("environment", "obstacles", i), o.name) for i, o in enumerate(spec.environment.obstacles)]
    for base, name in entries:
        if name == "env":
            report.error(base + ("name",), "`env` is reserved for environment surfaces (`env/<surface>`)",
                         "choose another name")
        elif name in bodies:
            report.error(base + ("name",), f"duplicate name `{name}`",
                         f"`{dotted(bodies[name])}` already has this name; robots, objects "
                         "and obstacles must all have different names")
        else:
            bodies[name] = base
    for i, robot in enumerate(spec.robots):
        _check_unique(robot.grippers, ("robots", i, "grippers"), "gripper", report)
    for i, obj in enumerate(spec.objects):
        _check_unique(obj.handles, ("objects", i, "handles"), "handle", report)
        _check_unique(obj.contact_surfaces, ("objects", i, "contact_surfaces"), "contact surface", report)
    _check_unique(spec.environment.contact_surfaces, ("environment", "contact_surfaces"),
                  "contact surface", report)


# --------------------------------------------------------------------------- files and URDFs


def check_robot_models(spec: Spec, base_dir: Path, report: Report) -> dict[str, UrdfInfo]:
    """Resolve and read each robot's URDF; check the links and joints the spec names."""
    urdfs: dict[str, UrdfInfo] = {}
    for i, robot in enumerate(spec.robots):
        base = ("robots", i)
        if robot.srdf is not None:
            resolve_reported(robot.srdf, base_dir, robot.package_dirs, "SRDF", base + ("srdf",), report)
        urdf_path = resolve_reported(robot.urdf, base_dir, robot.package_dirs, "URDF", base + ("urdf",), report)
        if urdf_path is None:
            continue
        try:
            info = read_urdf(urdf_path)
        except UrdfParseError as error:
            report.error(base + ("urdf",), str(error))
            continue
        _check_meshes(info, urdf_path, base_dir, robot.package_dirs, base + ("urdf",), report)
        info = _with_joint_limits(info, robot.joint_limits, base + ("joint_limits",), report)
        urdfs[robot.name] = info
        for g, gripper in enumerate(robot.grippers):
            where = base + ("grippers", g)
            _check_link(info, gripper.link, where + ("link",), report)
            for b, body in enumerate(gripper.bodies):
                _check_link(info, body, where + ("bodies", b), report)
            for j, finger in enumerate(gripper.joints):
                joint_path = where + ("joints", j)
                if _check_joint(info, finger.joint, joint_path + ("joint",), report, at_key=False):
                    _check_limits(info, finger.joint, finger.open, joint_path + ("open",), report)
                    _check_limits(info, finger.joint, finger.closed, joint_path + ("closed",), report)
        if robot.camera is not None:
            _check_link(info, robot.camera.link, base + ("camera", "link"), report)
        _check_joint_values(info, robot.locked_joints, base + ("locked_joints",), report)
        for f, foot in enumerate(robot.feet):
            _check_link(info, foot, base + ("feet", f), report)
    for i, robot in enumerate(spec.robots):
        (_check_planar_base if robot.base == "planar" else _check_base)(robot, ("robots", i), report)
        if robot.base_locked and robot.base != "planar":
            report.error(("robots", i, "base_locked"), "`base_locked` holds a planar base: it needs `base: planar`",
                         hint="set `base: planar`, or remove `base_locked`", at_key=True)
    return urdfs


def _with_joint_limits(info: UrdfInfo, limits: dict[str, list[float]], base: DocPath,
                       report: Report) -> UrdfInfo:
    """``info`` with the spec's ``joint_limits`` in place of the URDF's, each one checked.

    Every joint value of the spec (locked joints, finger values, the task) is then checked
    against the limits the planner respects. Limits wider than the URDF's are allowed, as
    HPP's ``setJointBounds`` allows them, with a warning: the URDF's are the hardware's.
    """
    joints = dict(info.joints)
    for joint, (lower, upper) in limits.items():
        if not _check_joint(info, joint, base + (joint,), report, at_key=True):
            continue
        if not lower < upper:
            report.error(base + (joint,), f"limits of joint `{joint}`: lower {lower:g} is not below "
                                          f"upper {upper:g}", "write [lower, upper]")
            continue
        urdf = info.joints[joint]
        if lower < urdf.lower - LIMIT_TOLERANCE or upper > urdf.upper + LIMIT_TOLERANCE:
            report.warning(base + (joint,), f"limits [{lower:g}, {upper:g}] of joint `{joint}` are wider "
                                            f"than its URDF's [{urdf.lower:g}, {urdf.upper:g}]",
                           "the planner will use them; the hardware may not reach that far")
        joints[joint] = dataclasses.replace(urdf, lower=float(lower), upper=float(upper))
    return dataclasses.replace(info, joints=joints) if limits else info


def _check_meshes(info: UrdfInfo, urdf_path: Path, base_dir: Path, package_dirs: list[str], path: DocPath,
                  report: Report) -> None:
    """Every mesh the URDF names must be found where building the world will look for it."""
    dirs = mesh_package_dirs(urdf_path, base_dir, package_dirs)
    missing = [(link, name) for link, name in info.meshes if resolve_urdf_mesh(name, urdf_path, dirs) is None]
    for link, name in missing[:3]:
        report.error(path, f"mesh `{name}` of link `{link}` in {urdf_path.name} not found; searched "
                           f"{urdf_path.parent} and {', '.join(dirs)}",
                     hint="fix the file name, or add the directory that holds the package to `package_dirs`")
    if len(missing) > 3:
        report.error(path, f"{len(missing) - 3} more meshes of {urdf_path.name} not found")


def _check_base(robot, base: DocPath, report: Report) -> None:
    if robot.base == "fixed":
        if robot.feet:
            report.error(base + ("feet",), "`feet` describe a legged robot: they need `base: floating`",
                         hint="set `base: floating`, or remove `feet`")
        if "balance" in robot.model_fields_set:
            report.error(base + ("balance",), "`balance` is for a legged robot: it needs `base: floating`",
                         hint="set `base: floating` (and `feet`), or remove `balance`", at_key=True)
        if "base_bounds" in robot.model_fields_set:
            report.error(base + ("base_bounds",), "`base_bounds` bound a moving base: a fixed base has none",
                         hint="set `base: floating` or `base: planar`, or remove `base_bounds`", at_key=True)
        return
    if robot.base_bounds is not None and len(robot.base_bounds) != 3:
        report.error(base + ("base_bounds",), "a floating base's base_bounds are [[x_min, x_max], [y_min, y_max], "
                     f"[z_min, z_max]]: {len(robot.base_bounds)} ranges given", hint="give the x, y and z ranges")
    for axis, (low, high) in zip("xyz", robot.base_bounds or [], strict=False):
        if low > high:
            report.error(base + ("base_bounds",), f"base_bounds: the {axis} range [{low:g}, {high:g}] is empty",
                         hint="write [lower, upper] with lower <= upper")
    if robot.balance == "sliding" and len(robot.feet) < 2:
        report.error(base + ("balance",), "`balance: sliding` keeps the pose of the other feet relative to the "
                     "first one: it needs two feet or more", hint="list every foot in `feet`")
    if not robot.feet:
        report.error(base + ("base",), "a floating-base robot needs its `feet` (links in contact with the ground)",
                     hint="list them, e.g. `feet: [FL_FOOT, FR_FOOT, HL_FOOT, HR_FOOT]`")


def _check_planar_base(robot, base: DocPath, report: Report) -> None:
    """A mobile base: no feet nor balance, a yaw-only base_pose, base_bounds of x and y holding it."""
    for key in ("feet", "balance"):
        if key in robot.model_fields_set:
            report.error(base + (key,), f"`{key}` is for a legged robot (`base: floating`); a planar base rolls "
                         "on the ground", hint=f"remove `{key}`", at_key=True)
    x, y, z, w = robot.base_pose.quaternion()
    if math.hypot(x, y) > 1e-9:
        report.error(base + ("base_pose", "orientation"), "a planar base turns about the vertical only: its "
                     f"base_pose orientation [{x:g}, {y:g}, {z:g}, {w:g}] tilts it",
                     hint="give a rotation about z, e.g. `rpy: [0, 0, yaw]`")
    bounds = robot.base_bounds
    if bounds is None:
        return
    if len(bounds) != 2:
        report.error(base + ("base_bounds",), f"a planar base's base_bounds are [[x_min, x_max], [y_min, y_max]]: "
                     f"{len(bounds)} ranges given", hint="give the x and the y range (the yaw is unbounded)")
        return
    for axis, (low, high), value in zip("xy", bounds, robot.base_pose.position, strict=False):
        if low > high:
            report.error(base + ("base_bounds",), f"base_bounds: the {axis} range [{low:g}, {high:g}] is empty",
                         hint="write [lower, upper] with lower <= upper")
        elif not low <= value <= high:
            report.error(base + ("base_pose", "position"), f"the base starts at {axis} = {value:g}, outside its "
                         f"base_bounds [{low:g}, {high:g}]", hint="move base_pose or widen base_bounds")


def _check_link(info: UrdfInfo, link: str, path: DocPath, report: Report) -> None:
    if link not in info.links:
        hint = did_you_mean(link, info.links) or "links: " + ", ".join(sorted(info.links))
        report.error(path, f"link `{link}` is not in the URDF (robot `{info.robot_name}`)", hint)


def _check_joint(info: UrdfInfo, joint: str, path: DocPath, report: Report, *, at_key: bool) -> bool:
    """True when ``joint`` is a movable joint of the URDF; else reports why not."""
    if joint not in info.joints:
        hint = did_you_mean(joint, info.movable_joints) or "movable joints: " + ", ".join(info.movable_joints)
        report.error(path, f"joint `{joint}` is not in the URDF (robot `{info.robot_name}`)", hint,
                     at_key=at_key)
        return False
    if not info.joints[joint].movable:
        report.error(path, f"joint `{joint}` is {info.joints[joint].type}: it has no value to set",
                     "name a revolute, prismatic or continuous joint", at_key=at_key)
        return False
    return True


def _check_limits(info: UrdfInfo, joint: str, value: float, path: DocPath, report: Report) -> None:
    limits = info.joints[joint]
    if not limits.within_limits(value, LIMIT_TOLERANCE):
        report.error(path, f"{value:g} is outside the limits of joint `{joint}` "
                           f"[{limits.lower:g}, {limits.upper:g}]")


def _check_joint_values(info: UrdfInfo, values: dict[str, float], base: DocPath, report: Report) -> None:
    for joint, value in values.items():
        if _check_joint(info, joint, base + (joint,), report, at_key=True):
            _check_limits(info, joint, value, base + (joint,), report)


def _check_obstacle_joints(urdf_path: Path, values: dict[str, float], path: DocPath, report: Report) -> None:
    try:
        info = read_urdf(urdf_path)
    except UrdfParseError as error:
        report.error(path, str(error))
        return
    _check_joint_values(info, values, path, report)


def check_geometry_files(spec: Spec, base_dir: Path, report: Report) -> None:
    """URDFs of objects and obstacles, and mesh files of ``shape: {type: mesh}``, must exist."""
    owners = [(("objects", i), o) for i, o in enumerate(spec.objects)]
    owners += [(("environment", "obstacles", i), o) for i, o in enumerate(spec.environment.obstacles)]
    for base, owner in owners:
        if owner.urdf is not None:
            path = resolve_reported(owner.urdf, base_dir, owner.package_dirs, "URDF", base + ("urdf",), report)
            if path is not None and getattr(owner, "joints", None):
                _check_obstacle_joints(path, owner.joints, base + ("joints",), report)
        elif getattr(owner, "joints", None):
            report.error(base + ("joints",), "`joints` hold the joints of a URDF obstacle: a shape has none",
                         "remove `joints`, or give the obstacle as a `urdf`")
        if owner.urdf is None and owner.package_dirs:
            report.warning(base + ("package_dirs",), "`package_dirs` is for a URDF: a shape does not use it",
                           "remove it")
        if owner.shape is not None and owner.shape.type == "mesh":
            resolve_reported(owner.shape.file, base_dir, owner.package_dirs, "mesh", base + ("shape", "file"), report)


# --------------------------------------------------------------------------- geometry


def check_polygons(spec: Spec, report: Report) -> None:
    surfaces = [(("objects", i, "contact_surfaces", j), s)
                for i, o in enumerate(spec.objects) for j, s in enumerate(o.contact_surfaces)]
    surfaces += [(("environment", "contact_surfaces", j), s)
                 for j, s in enumerate(spec.environment.contact_surfaces)]
    for base, surface in surfaces:
        problem = polygon_problem(surface.polygon)
        if problem is not None:
            report.error(base + ("polygon",), *problem)


def normalize_quaternions(spec: Spec, report: Report) -> None:
    """Warn about, and normalize, every quaternion whose norm is not 1."""
    for path, pose in _poses(spec, ()):
        if pose.orientation is None:
            continue
        norm = math.sqrt(sum(c * c for c in pose.orientation))
        if abs(norm - 1.0) > QUATERNION_TOLERANCE:
            pose.orientation = [c / norm for c in pose.orientation]
            shown = ", ".join(f"{c:.6g}" for c in pose.orientation)
            report.warning(path + ("orientation",), f"quaternion has norm {norm:.6g}, not 1; "
                           f"normalized to [{shown}]", "quaternions are [x, y, z, w]")


def _poses(value: object, path: DocPath):
    """(path, Pose) for every pose inside ``value``, depth first."""
    if isinstance(value, Pose):
        yield path, value
    elif isinstance(value, BaseModel):
        for name in type(value).model_fields:
            yield from _poses(getattr(value, name), path + (name,))
    elif isinstance(value, list):
        for index, item in enumerate(value):
            yield from _poses(item, path + (index,))
    elif isinstance(value, dict):
        for key, item in value.items():
            yield from _poses(item, path + (key,))


# --------------------------------------------------------------------------- task


def _check_goal_bases(spec: Spec, report: Report) -> None:
    """``goal.base_poses`` name floating-base robots that have a ``goal.robots`` configuration."""
    goal = spec.task.goal
    floating = {r.name for r in spec.robots if r.base == "floating"}
    for robot in goal.base_poses:
        if robot not in floating or robot not in goal.robots:
            why = (f"robot `{robot}` has no floating base" if robot not in floating
                   else f"robot `{robot}` has no goal configuration in `goal.robots`")
            report.error(("task", "goal", "base_poses", robot), f"a goal base pose is part of a whole-body goal "
                         f"configuration: {why}", "give `goal.robots` the robot's joints, and `base: floating` "
                         "with its `feet`", at_key=True)


def check_task(spec: Spec, urdfs: dict[str, UrdfInfo], report: Report) -> None:
    """The task names existing robots and objects; every object starts somewhere."""
    robots = [r.name for r in spec.robots]
    objects = [o.name for o in spec.objects]
    for section in ("initial", "goal"):
        state = getattr(spec.task, section)
        for robot, values in state.robots.items():
            path = ("task", section, "robots", robot)
            if robot not in robots:
                report.error(path, f"no robot is named `{robot}`",
                             did_you_mean(robot, robots) or "robots: " + ", ".join(robots), at_key=True)
            elif robot in urdfs:
                _check_joint_values(urdfs[robot], values, path, report)
        for obj in state.objects:
            if obj not in objects:
                hint = did_you_mean(obj, objects) or ("objects: " + ", ".join(objects) if objects
                                                      else "the spec has no `objects`")
                report.error(("task", section, "objects", obj), f"no object is named `{obj}`", hint,
                             at_key=True)
    for obj in spec.objects:
        if obj.name not in spec.task.initial.objects:
            report.error(("task", "initial", "objects"), f"object `{obj.name}` has no initial pose",
                         f"add `{obj.name}: {{pose: {{position: [x, y, z]}}}}`", at_key=True)
    goal = spec.task.goal
    _check_goal_bases(spec, report)
    if not goal.objects and not goal.robots:
        report.warning(("task", "goal"), "the goal is empty: there is nothing to plan",
                       "give `goal.objects` placements or a `goal.robots` configuration", at_key=True)
    by_name = {o.name: (i, o) for i, o in enumerate(spec.objects)}
    for obj in goal.objects:
        if obj in by_name:
            index, model = by_name[obj]
            if not model.handles:
                report.warning(("objects", index), f"object `{obj}` has a goal but no handles: "
                               "nothing can grasp it", "add `handles`")
            if not model.contact_surfaces:
                report.warning(("objects", index), f"object `{obj}` has a goal but no contact "
                               "surfaces: it cannot be placed", "add `contact_surfaces`")


def check_placement_margins(spec: Spec, report: Report) -> None:
    """Initial and goal placements keep the whole contact polygon on its support (see spec.placements)."""
    from taskc.spec.placements import edge_excess

    for section in ("initial", "goal"):
        for name, placement in getattr(spec.task, section).objects.items():
            for surface, support, excess, radius in edge_excess(spec, name, placement.pose)[:1]:
                report.error(("task", section, "objects", name, "pose", "position"),
                             f"the {section} placement of `{name}` puts its surface `{surface}` on `env/{support}` "
                             f"{excess:.4g} m too close to the edge: its centre must stay {radius:.4g} m (the "
                             "contact polygon's radius) inside the support polygon, so that the whole polygon "
                             "lies on it", "move the object inwards, or enlarge the support polygon")


def check_transition_weights(spec: Spec, report: Report) -> None:
    """Each pattern compiles (which transitions it matches, ``taskc graph`` knows)."""
    for i, rule in enumerate(spec.planner.transition_weights):
        for j, pattern in enumerate(rule.transitions):
            compile_pattern(pattern, ("planner", "transition_weights", i, "transitions", j), report,
                            "whole transition names")


def check_grasp_rules(spec: Spec, report: Report) -> bool:
    """Each rule's patterns compile and match at least one scoped gripper / handle; True if all compile."""
    grippers, handles = gripper_names(spec), handle_names(spec)
    compiled = True
    for i, rule in enumerate(spec.grasp_rules):
        for key, names, what in (("grippers", grippers, "gripper"), ("handles", handles, "handle")):
            for j, pattern in enumerate(getattr(rule, key)):
                path = ("grasp_rules", i, key, j)
                regex = compile_pattern(pattern, path, report)
                if regex is None:
                    compiled = False
                    continue
                if not any(regex.fullmatch(name) for name in names):
                    listed = ", ".join(names) if names else "none"
                    form = "<robot>/<gripper>" if what == "gripper" else "<object>/<handle>"
                    report.error(path, f"pattern {pattern!r} matches no {what}",
                                 f"it must match a whole `{form}` name; {what}s: {listed}")
    return compiled


def check_handles_graspable(spec: Spec, decisions: dict, report: Report) -> None:
    """Every handle is allowed to some gripper (the graph refuses a handle no gripper may take).

    ``decisions`` are :func:`~taskc.spec.rules.grasp_decisions`; without any gripper no rule
    decides anything and nothing is reported here.
    """
    for i, obj in enumerate(spec.objects):
        for j, handle in enumerate(obj.handles):
            name = f"{obj.name}/{handle.name}"
            verdicts = [verdict for (_, h), verdict in decisions.items() if h == name]
            if not verdicts or any(allowed for allowed, _ in verdicts):
                continue
            deciding = sorted({index for _, index in verdicts})
            rules = ", ".join(f"grasp_rules[{k}] (line {_line(report, ('grasp_rules', k))})"
                              for k in deciding)
            verb = "forbids" if len(deciding) == 1 else "forbid"
            report.error(("objects", i, "handles", j),
                         f"no gripper may grasp handle `{name}`: {rules} {verb} it to every gripper",
                         "allow it in a later rule (the last rule that matches decides), "
                         "or remove the handle")


def _line(report: Report, path: DocPath) -> str:
    where = report.source_map.value(path)
    return "?" if where is None else str(where.line)


def check_reach(spec: Spec, urdfs: dict[str, UrdfInfo], decisions: dict, report: Report) -> None:
    """An object to move must be held where it starts and where it ends, within some gripper's reach.

    The reach of a grasp is the bound of :mod:`taskc.spec.reach` (URDF chain, gripper
    and handle offsets): an object whose origin lies farther than it from the base of
    every robot allowed to grasp it cannot be picked there or put there. It is an
    error, or a warning when another object has contact surfaces it might ride on.
    Nothing is decided when a robot's reach is unknown (unread URDF, floating base).
    """
    reaches = _gripper_reaches(spec, urdfs)
    if reaches is None:
        return
    for obj in spec.objects:
        start, goal = spec.task.initial.objects.get(obj.name), spec.task.goal.objects.get(obj.name)
        if start is None or goal is None or _same_pose(start.pose, goal.pose, spec.task.goal):
            continue
        may_ride = any(other.contact_surfaces for other in spec.objects if other is not obj)
        for section, placement in (("initial", start), ("goal", goal)):
            position = placement.pose.position
            beyond = _out_of_reach(obj, position, reaches, decisions)
            if not beyond:
                continue
            where = "; ".join(f"{distance:.2f} m from robot `{robot}`'s base, which reaches at most "
                              f"{reach:.2f} m" for robot, (distance, reach) in beyond.items())
            shown = ", ".join(f"{c:g}" for c in position)
            message = (f"object `{obj.name}` at [{shown}] ({section} pose) is out of reach of every "
                       f"gripper allowed to grasp it: {where}")
            hint = ("move it or the robots' `base_pose` closer; the reach is an upper bound: the "
                    "URDF joint offsets from the base to the gripper, plus the gripper's and the "
                    "handle's offsets")
            path = ("task", section, "objects", obj.name, "pose", "position")
            if may_ride:
                report.warning(path, message + " (unless it rides on another object)", hint)
            else:
                report.error(path, message, hint)


def _gripper_reaches(spec: Spec, urdfs: dict[str, UrdfInfo]) -> dict | None:
    """gripper name -> (robot name, base position, reach bound), or None if one is unknown."""
    reaches = {}
    for robot in spec.robots:
        info = urdfs.get(robot.name)
        if robot.base != "fixed" or info is None:
            return None
        for gripper in robot.grippers:
            if gripper.link not in info.links:
                return None
            reach = chain_reach(info, gripper.link) + math.dist(gripper.pose.position, (0, 0, 0))
            reaches[f"{robot.name}/{gripper.name}"] = (robot.name, robot.base_pose.position, reach)
    return reaches


def _out_of_reach(obj, position, reaches: dict, decisions: dict) -> dict[str, tuple[float, float]]:
    """robot -> (distance, longest reach) if no allowed grasp of ``obj`` reaches ``position``, else {}."""
    beyond: dict[str, tuple[float, float]] = {}
    for handle in obj.handles:
        offset = math.dist(handle.pose.position, (0, 0, 0))
        for gripper, (robot, base, reach) in reaches.items():
            if not decisions[(gripper, f"{obj.name}/{handle.name}")][0]:
                continue
            distance = math.dist(position, base)
            if distance <= reach + offset:
                return {}
            beyond[robot] = (distance, max(reach + offset, beyond.get(robot, (0.0, 0.0))[1]))
    return beyond


def _same_pose(a: Pose, b: Pose, goal) -> bool:
    """Whether poses ``a`` and ``b`` agree within the goal's position and orientation tolerances."""
    dot = abs(sum(x * y for x, y in zip(a.quaternion(), b.quaternion(), strict=False)))
    angle = 2.0 * math.acos(min(1.0, dot))
    return (math.dist(a.position, b.position) <= goal.position_tolerance
            and angle <= goal.orientation_tolerance)


def check_tags(spec: Spec, report: Report) -> None:
    """A tag id is used once in the whole spec (objects, grippers, obstacles): the detector
    cannot tell two apart. An obstacle's tags lie on its surface
    (:func:`check_obstacle_tags_on_surface`)."""
    first: dict[int, str] = {}
    carriers = [(("objects", i), obj.name, obj.tags) for i, obj in enumerate(spec.objects)]
    carriers += [(("robots", i, "grippers", k), f"{robot.name}/{gripper.name}", gripper.tags)
                 for i, robot in enumerate(spec.robots) for k, gripper in enumerate(robot.grippers)]
    carriers += [(("environment", "obstacles", i), f"env/{obstacle.name}", obstacle.tags)
                 for i, obstacle in enumerate(spec.environment.obstacles)]
    for prefix, owner, owner_tags in carriers:
        for j, tag in enumerate(owner_tags):
            path = (*prefix, "tags", j, "id")
            if tag.id in first:
                report.error(path, f"tag id {tag.id} is already used by `{first[tag.id]}`",
                             "every tag in the scene needs its own id")
            else:
                first[tag.id] = f"{owner}.tags[{j}]"
    check_obstacle_tags_on_surface(spec, report)


#: How far (m) an obstacle's tag centre may lie from the obstacle's surface, and how far (rad)
#: its normal may turn from the face's, before ``taskc validate`` warns.
TAG_SURFACE_TOLERANCE = 5e-3
TAG_NORMAL_TOLERANCE = math.radians(5.0)


def check_obstacle_tags_on_surface(spec: Spec, report: Report) -> None:
    """Warn when a tag of a primitive obstacle is not flat on its surface.

    The visibility prediction never lets a tag's own carrier occlude it, so a tag buried
    inside the table, or floating above it, would be predicted visible where no camera
    could detect it as written. For a box, cylinder or sphere (centred on the obstacle
    frame) the tag centre ``p`` must lie within :data:`TAG_SURFACE_TOLERANCE` of the
    surface (signed distance) and the tag's z axis within :data:`TAG_NORMAL_TOLERANCE` of
    the outward normal of the nearest face. Meshes and URDF obstacles are not checked.
    """
    for i, obstacle in enumerate(spec.environment.obstacles):
        shape = obstacle.shape
        if shape is None or shape.type == "mesh":
            continue
        for j, tag in enumerate(obstacle.tags):
            x, y, z, w = tag.pose.quaternion()
            z_axis = (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))
            distance, normal = _signed_distance(shape, tag.pose.position)
            angle = math.acos(max(-1.0, min(1.0, sum(a * b for a, b in zip(z_axis, normal, strict=False)))))
            path = ("environment", "obstacles", i, "tags", j, "pose")
            where = f"tag {tag.id} on obstacle `{obstacle.name}`"
            if abs(distance) > TAG_SURFACE_TOLERANCE:
                side = "outside" if distance > 0 else "inside"
                report.warning(path, f"{where} is {abs(distance) * 1000:.0f} mm {side} the "
                                     f"obstacle's {shape.type}, not on its surface",
                               "put its centre on a face; the pose is in the obstacle frame, whose "
                               "origin is the shape's centre")
            elif angle > TAG_NORMAL_TOLERANCE:
                report.warning(path, f"{where} is not flat on the face it lies on: its z axis is "
                                     f"{math.degrees(angle):.0f}° from the face's outward normal "
                                     f"[{', '.join(f'{c:g}' for c in normal)}]",
                               "turn the tag so that its z axis points out of the face")


def _signed_distance(shape, point) -> tuple[float, tuple[float, float, float]]:
    """Signed distance (m, > 0 outside) of ``point`` to a centred primitive, and the outward
    normal of its nearest face."""
    px, py, pz = point
    if shape.type == "sphere":
        norm = math.hypot(px, py, pz)
        normal = (px / norm, py / norm, pz / norm) if norm > 1e-12 else (0.0, 0.0, 1.0)
        return norm - shape.radius, normal
    if shape.type == "cylinder":  # axis z
        rho = math.hypot(px, py)
        excess = (rho - shape.radius, abs(pz) - shape.length / 2)
        radial = (px / rho, py / rho, 0.0) if rho > 1e-12 else (1.0, 0.0, 0.0)
        normal = radial if excess[0] > excess[1] else (0.0, 0.0, math.copysign(1.0, pz))
    else:  # box
        excess = tuple(abs(c) - s / 2 for c, s in zip(point, shape.size, strict=False))
        axis = max(range(3), key=lambda k: excess[k])
        normal = tuple(math.copysign(1.0, point[k]) if k == axis else 0.0 for k in range(3))
    outside = math.sqrt(sum(max(e, 0.0) ** 2 for e in excess))
    return outside + min(max(excess), 0.0), normal
