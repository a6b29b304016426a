"""A release regulates the leaving gripper against where the object was when the fingers opened.

Box flip, campaign trial 9 (before): the fingers opened, a finger kept touching the box, and the
release's relative task, measured against the box as seen, showed no error while the box moved
with the gripper: the retreat carried it 49 mm and turned it 8°. Against the :class:`Anchor`
(the box's pose at opening, world-fixed on a surface or fixed in the hand still holding it) the
gripper retreats as planned. Real planner, PlaCo stacks, kinematic joints.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from taskc.run.control import Anchor, SegmentController, build_robots


def _dragged_release(world, bundle, anchored: bool) -> tuple[float, float]:
    """The last release run kinematically while the measured cube moves with the gripper (a finger
    dragging it): how far the gripper ends from its planned final world pose (m), and how far the
    cube was dragged (m)."""
    index = max(s.index for s in bundle.segments if s.kind == "release")
    names = [f"panda/{j}" for j in world.robot_joint_names["panda"]]
    arm = tuple(j for j in names if "finger" not in j)
    controller = SegmentController(world, bundle, index, build_robots(bundle), arm)
    gripper, cube = controller.segment.roles.gripper, "cube"
    q = controller.reference(0).copy()
    rows = np.array([world.model.idx_qs[world.model.getJointId(j)] for j in arm])
    pose = controller.pose
    grasp = pose(gripper, q).actInv(pose(cube, q))  # the cube stuck to the gripper from here on
    start = pose(cube, q)
    if anchored:
        controller.anchor = Anchor.measured(cube, None, q, pose)
    fingers = {j.split("/", 1)[1]: float(q[world.model.idx_qs[world.model.getJointId(j)]])
               for j in names if "finger" in j}
    encoders = {"panda": {**{j.split("/", 1)[1]: float(v) for j, v in zip(arm, q[rows], strict=True)}, **fingers}}
    controller.start(q, encoders)
    for k in range(controller.ticks - 1):
        q[rows] = controller.targets(k, q, encoders)
        encoders["panda"].update({j.split("/", 1)[1]: float(v) for j, v in zip(arm, q[rows], strict=True)})
        world.set_object_pose(q, cube, pose(gripper, q) * grasp)
    planned = pose(gripper, controller.reference(controller.ticks - 1))
    final = pose(gripper, q)
    dragged = float(np.linalg.norm(pose(cube, q).translation - start.translation))
    return float(np.linalg.norm(pin.log6(planned.actInv(final)).vector[:3])), dragged


def test_an_anchored_release_retreats_as_planned_while_the_object_is_dragged(pick_place_bundle):
    world, bundle = pick_place_bundle
    chased, chased_drag = _dragged_release(world, bundle, anchored=False)
    kept, kept_drag = _dragged_release(world, bundle, anchored=True)
    print(f"gripper off its planned retreat: {chased * 1e3:.1f} mm against the cube as seen, "
          f"{kept * 1e3:.2f} mm against the anchor; cube dragged {chased_drag * 1e3:.1f} / {kept_drag * 1e3:.1f} mm")
    # Against the cube as seen, the gripper never reaches its retreat: it keeps moving, cube in tow.
    assert chased > 0.02 and chased_drag > 0.02
    assert kept < 0.002  # against the anchor, the planned retreat (the drag is the finger's, not chased)
    assert kept_drag < chased_drag


def test_anchor_pose_follows_its_carrier(pick_place_bundle):
    """Released into another hand, the anchor moves with that hand (measured grasp at opening)."""
    world, bundle = pick_place_bundle
    q = bundle.segment_data(0).q[0].copy()
    pose = SegmentController(world, bundle, 0, build_robots(bundle), ()).pose
    anchor = Anchor.measured("cube", "panda/gripper", q, pose)
    assert anchor.drift(q, pose) == pytest.approx((0.0, 0.0), abs=1e-9)
    joint = world.model.idx_qs[world.model.getJointId("panda/panda_joint1")]
    q[joint] += 0.1  # the hand moves, the cube as measured stays: it is off the anchor by the hand's motion
    moved, _ = anchor.drift(q, pose)
    expected = np.linalg.norm(anchor.pose(q, pose).translation - pose("cube", q).translation)
    assert moved == pytest.approx(expected, rel=1e-6) and moved > 0.01


def test_a_release_fails_when_the_object_did_not_stay_put(pick_place_bundle):
    """The supervisor's check after a release onto a surface: the measured object within the error
    bound (1 cm) of its anchor; released into another hand, not checked (that hand re-measures it)."""
    from types import SimpleNamespace

    from taskc.run.report import FailureCause
    from taskc.run.supervisor import Supervisor, SupervisorSettings

    world, bundle = pick_place_bundle
    index = max(s.index for s in bundle.segments if s.kind == "release")
    controller = SegmentController(world, bundle, index, build_robots(bundle), ())
    q = bundle.segment_data(index).q[0].copy()
    failures = []
    supervisor = SimpleNamespace(settings=SupervisorSettings(), estimate=SimpleNamespace(q_measured=q),
                                 _fail=lambda *args: failures.append(args), released=None)
    check = Supervisor._stayed_put.__get__(supervisor)
    segment = bundle.segments[index]
    cube = world.objects["cube"].q_slice.start

    supervisor.released = Anchor.measured("cube", None, q, controller.pose)
    q[cube] += 0.006  # 6 mm: within the bound
    assert check(index, segment, controller) and not failures
    q[cube] += 0.006  # 12 mm from where the fingers opened
    assert not check(index, segment, controller)
    assert failures[0][1] == FailureCause.ERROR_BEYOND_BOUND and "while the gripper left it" in failures[0][2]

    supervisor.released = Anchor.measured("cube", "panda/gripper", q, controller.pose)
    q[cube] += 0.02
    assert check(index, segment, controller) and len(failures) == 1


def _box_flip_trial(tmp_path, seed: int):
    """A box-flip campaign trial in PyBullet: seed ``seed`` planned and compiled (real planner and compiler),
    run with oracle vision on its fault draw ``box_flip_trial<seed>_faults.yaml``; ``(world, run result)``."""
    from pathlib import Path

    from taskc.control import compile_bundle, write_bundle
    from taskc.graph import build_graph
    from taskc.plan.planner import plan_spec
    from taskc.run.runner import RunOptions, run_bundle
    from taskc.world import build_world

    spec = Path(__file__).resolve().parent.parent / "specs" / "dual_panda_box_flip.yaml"
    outcome = plan_spec(spec, tmp_path / "plan.json", seed=seed)
    assert outcome.success
    world = build_world(spec)
    bundle = write_bundle(compile_bundle(outcome.plan, build_graph(world), world=world), tmp_path / "bundle")
    faults = Path(__file__).resolve().parent / f"box_flip_trial{seed}_faults.yaml"
    return world, run_bundle(bundle, RunOptions(vision="oracle", seed=seed, faults_file=faults))


@pytest.mark.slow
def test_box_flip_release_leaves_the_box_where_it_was_put(tmp_path):
    """Campaign trial 0 (seed 0 and its fault draw, in ``box_flip_trial0_faults.yaml``), real planner,
    PyBullet and PlaCo, oracle vision. With the Panda URDF's friction anchors left on while the
    fingers opened, the last release slid the box 8.6 mm along the table at the finger's speed and
    turned it 5°: 6.65 mm / 5.3° at the end, a failure. Anchors dropped at the opening: a success."""
    world, result = _box_flip_trial(tmp_path, 0)
    assert result.report.success, result.report.failure
    release = max(s.index for s in result.report.segments if s.kind == "release")
    start, end = (result.log.segments[release].t_start, result.log.segments[release].t_end)
    boxes = [world.object_pose(q, "box").translation for t, q in result.log.trajectory if start <= t <= end]
    assert np.linalg.norm(boxes[-1] - boxes[0]) < 0.002  # put down, not dragged


def test_a_release_anchors_on_the_hand_that_still_holds_the_object(pick_place_bundle):
    """The carrier comes from the plan's roles (who holds the object at the segment's end), not from
    the supervisor's ``held``, which keeps one gripper per object: a change of hands undone (the
    second gripper lets go again, the box flip's trial 25) left no carrier, so the box, moving with
    the first hand, was anchored in the world and the stays-put check failed the run."""
    from types import SimpleNamespace

    from taskc.run.supervisor import Supervisor

    world, bundle = pick_place_bundle
    index = max(s.index for s in bundle.segments if s.kind == "release")
    controller = SegmentController(world, bundle, index, build_robots(bundle), ())
    q = bundle.segment_data(index).q[0].copy()
    handle = next(h for h, info in world.handles.items() if info.object == "cube")
    supervisor = SimpleNamespace(world=world, estimate=SimpleNamespace(q_measured=q), held={})
    anchor_of = Supervisor._release_anchor.__get__(supervisor)

    def segment(held_at_end):
        roles = SimpleNamespace(object="cube", gripper="other/gripper", held_at_end=held_at_end)
        return SimpleNamespace(kind="release", roles=roles)

    assert anchor_of(segment([("panda/gripper", handle)]), controller).carrier == "panda/gripper"
    assert anchor_of(segment([]), controller).carrier is None
    assert anchor_of(SimpleNamespace(kind="put", roles=segment([]).roles), controller) is None


def _release_from_a_slipped_grasp(world, bundle, retreat: bool) -> tuple[float, float]:
    """The last release run kinematically, the cube resting 8 mm / 8° off the grasp the plan expects
    (a slip in the hand, as the put left it): how far the gripper moves sideways (across its approach
    axis) in the segment's first fifth, while the open fingers still surround the cube, and how far it
    ends from the planned pregrasp relative to the cube (m)."""
    from taskc.run.retreat import Retreat

    index = max(s.index for s in bundle.segments if s.kind == "release")
    names = [f"panda/{j}" for j in world.robot_joint_names["panda"]]
    arm = tuple(j for j in names if "finger" not in j)
    controller = SegmentController(world, bundle, index, build_robots(bundle), arm)
    gripper, pose = controller.segment.roles.gripper, controller.pose
    q = controller.reference(0).copy()
    slip = pin.SE3(pin.utils.rpyToMatrix(0.0, np.radians(8.0), 0.0), np.array([0.008, 0.0, 0.0]))
    world.set_object_pose(q, "cube", pose(gripper, q) * slip * pose(gripper, q).actInv(pose("cube", q)))
    released = Anchor.measured("cube", None, q, pose)
    references = controller.data.array(controller.servoed[0].reference.key)
    plan = Retreat.measured(released, references, pose(gripper, q), pose("cube", q)) if retreat else None
    controller.anchor = plan.anchor(0) if plan else released
    start = pose(gripper, q)
    rows = np.array([world.model.idx_qs[world.model.getJointId(j)] for j in arm])
    fingers = {j.split("/", 1)[1]: float(q[world.model.idx_qs[world.model.getJointId(j)]])
               for j in names if "finger" in j}
    encoders = {"panda": {**{j.split("/", 1)[1]: float(v) for j, v in zip(arm, q[rows], strict=True)}, **fingers}}
    controller.start(q, encoders)
    sideways = 0.0
    for k in range(controller.ticks - 1):
        if plan:
            controller.anchor = plan.anchor(k)
        q[rows] = controller.targets(k, q, encoders)
        encoders["panda"].update({j.split("/", 1)[1]: float(v) for j, v in zip(arm, q[rows], strict=True)})
        if k < controller.ticks // 5:
            moved = start.rotation.T @ (pose(gripper, q).translation - start.translation)  # start gripper frame
            sideways = max(sideways, float(np.linalg.norm(moved[:2])))  # gripper z is the approach axis
    final = pose(gripper, q).actInv(pose("cube", q)).actInv(pin.XYZQUATToSE3(references[-1]))
    return sideways, float(np.linalg.norm(final.translation))


def test_a_release_retreats_from_the_grasp_it_holds(pick_place_bundle):
    """Box-flip trials 6 and 25: the fingers opened 12-18 mm / 9° off the planned grasp; regulated against
    the box from the first tick, the hand closed that error with its open fingers and palm around the box,
    struck it and knocked it out of the other hand (object_dropped). Along the :class:`Retreat` the
    gripper starts where it is and makes the correction while it backs away: by the end it stands at the
    planned pregrasp relative to the cube all the same."""
    world, bundle = pick_place_bundle
    chased_sideways, chased_final = _release_from_a_slipped_grasp(world, bundle, retreat=False)
    kept_sideways, kept_final = _release_from_a_slipped_grasp(world, bundle, retreat=True)
    print(f"sideways in the first fifth, fingers around the cube: {chased_sideways * 1e3:.1f} mm against the cube "
          f"from the start, {kept_sideways * 1e3:.2f} mm along the retreat; off the planned pregrasp at the end "
          f"{chased_final * 1e3:.2f} / {kept_final * 1e3:.2f} mm")
    assert chased_sideways > 0.003  # the slip corrected at once, with the fingers around the cube
    assert kept_sideways < 0.0015
    assert kept_final < 0.002  # the last of the correction lags its reference by a tick or two


def test_box_flip_hand_change_release_leaves_the_box_in_the_other_hand(tmp_path):
    """Campaign trial 176 (seed 176 and its fault draw, ``box_flip_trial176_faults.yaml``), real planner,
    PyBullet and PlaCo, oracle vision. The left hand carries the box through the flip (a turn of about
    130°) with its fingers' contact points kept by Bullet (friction anchors), their normals still in
    the world axes of the grasp. When the fingers opened for the change of hands, a point whose old
    normal pointed along the finger's opening motion pulled the box out of the right hand: the release
    ended 26.5 mm off (``error_beyond_bound``). With the fingers' contact points dropped at the opening
    (``Simulation._renew_contacts``), the box stays in the right hand and the run succeeds."""
    world, result = _box_flip_trial(tmp_path, 176)
    release = next(s for s in result.log.segments if s.kind == "release")  # the change of hands
    assert release.ok, result.report.failure
    in_hand = [world.frame_pose(q, "right/gripper").actInv(world.object_pose(q, "box"))
               for t, q in result.log.trajectory if release.t_start <= t <= release.t_end]
    moved = in_hand[0].actInv(in_hand[-1])
    print(f"box in the right hand during the release: {np.linalg.norm(moved.translation) * 1e3:.2f} mm, "
          f"{np.degrees(np.linalg.norm(pin.log3(moved.rotation))):.2f} deg; report {result.report.objects}")
    assert np.linalg.norm(moved.translation) < 0.002
    assert result.report.success, result.report.failure
