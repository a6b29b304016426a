"""Evidence on REAL plans (taskc.plan, seed 0, planned once per session for every example spec).

For every example: each segment's stack instantiates in PlaCo; replaying the bundle open
loop in PlaCo alone, with the plan's configurations as the measurements of everything
outside each robot, reproduces the plan within 1 mm on every gripper frame and every
held object frame. Compile time is a benchmark's (benchmarks/compile_bench.py), not a test's.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from taskc.errors import CompileError

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted(p.stem for p in (ROOT / "specs").glob("*.yaml"))


def _get(real_plans, name):
    if real_plans.get(name) is None:
        pytest.fail(f"the planner found no plan for {name} with seed 0")
    return real_plans[name]


@pytest.fixture(scope="session")
def compiled(real_plans):
    from taskc.control import compile_bundle

    bundles = {}
    for name in EXAMPLES:
        if real_plans.get(name) is None:
            continue
        world, graph, plan = real_plans[name]
        compile_bundle(plan, graph, world=world)  # warm the template cache
        bundles[name] = compile_bundle(plan, graph, world=world)
    return bundles


@pytest.mark.parametrize("name", EXAMPLES)
def test_roles_and_stacks_follow_the_transitions(name, real_plans, compiled):
    _, _, plan = _get(real_plans, name)
    bundle = compiled[name]
    assert [s.transition for s in bundle.segments] == [s.transition for s in plan.segments]
    for segment in bundle.segments:
        assert segment.roles.source == "graph"
        relations = [t.relation for t in segment.tasks if t.type == "relative_pose"]
        expected = {"grasp": ["object_in_gripper"], "release": ["object_in_gripper"],
                    "lift": ["object_in_surface"], "put": ["object_in_surface"]}.get(segment.kind)
        if expected is not None:
            assert relations == expected, segment.transition
        if segment.kind == "grasp":
            assert [a.command for a in segment.gripper_actions.at_end] == ["close"]


@pytest.mark.parametrize("name", EXAMPLES)
def test_open_loop_replay_within_one_millimetre(name, real_plans, compiled, tmp_path):
    from taskc.control import load_bundle, write_bundle
    from taskc.run.replay import replay_bundle

    world, _, _ = _get(real_plans, name)
    bundle = load_bundle(write_bundle(compiled[name], tmp_path / "bundle"))
    report = replay_bundle(bundle, world)
    grippers = set(world.grippers)
    assert grippers <= set(report.position_error)
    assert set(report.position_error) - grippers, "no held object frame was compared"
    for frame, error in report.position_error.items():
        assert error < 1e-3, f"{name}: {frame} off by {error * 1e3:.3f} mm"
    assert report.min_scale > 0.5  # scaled tasks were never starved
    print(f"{name}: replay max error per frame (mm):",
          {k: round(v * 1e3, 4) for k, v in report.position_error.items()})


def test_plan_on_another_graph_is_refused(real_plans):
    from taskc.control import compile_bundle
    from taskc.graph import build_graph

    world, _, plan = _get(real_plans, "panda_pick_place")
    unpruned = build_graph(world, prune=False)  # another graph hash than the planner's pruned graph
    with pytest.raises(CompileError, match="the plan was made on graph"):
        compile_bundle(plan, unpruned, world=world)


def test_plan_of_an_edited_spec_is_refused(real_plans):
    from taskc.control import compile_bundle

    world, graph, plan = _get(real_plans, "panda_pick_place")
    # as if the spec had been edited after planning
    edited = plan.model_copy(update={"spec": plan.spec.model_copy(update={"sha256": "0" * 64})})
    with pytest.raises(CompileError, match="changed since the plan was made"):
        compile_bundle(edited, graph, world=world)
