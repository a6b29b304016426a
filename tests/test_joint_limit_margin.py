"""The planner's joint-limit margin (``planner.joint_limit_margin``): plans stay off the joint limits.

A box-flip plan whose hand-change grasp had a wrist joint exactly at its limit (seed 8 of the
campaign before the margin, right arm joint 4, margin 0.000 rad) left the visual servoing no room
to correct a slipped box: the grasp ended 152 mm off. These tests use the real world model,
projector and planner.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from taskc.graph import Projector, build_graph
from taskc.world import build_world

SPECS = Path(__file__).resolve().parent.parent / "specs"
FLIP = SPECS / "dual_panda_box_flip.yaml"
MARGIN = 0.15  # the box flip's planner.joint_limit_margin (the default is 0.02)


@pytest.fixture(scope="module")
def world():
    return build_world(FLIP)


def _arm_q(world) -> np.ndarray:
    return np.array(sorted(int(i) for indices in world.robot_q.values() for i in np.atleast_1d(indices)
                           if int(i) not in world.locked_q))


def _margins(world, qs: np.ndarray) -> np.ndarray:
    """Smallest distance of each configuration's unlocked arm joints to the model's limits."""
    arm = _arm_q(world)
    lower, upper = world.model.lowerPositionLimit[arm], world.model.upperPositionLimit[arm]
    return np.minimum(qs[:, arm] - lower, upper - qs[:, arm]).min(axis=1)


def test_planning_limits_pull_in_unlocked_joints_only(world):
    assert world.spec.planner.joint_limit_margin == MARGIN
    model, arm = world.model, _arm_q(world)
    assert np.allclose(world.planning_lower[arm], model.lowerPositionLimit[arm] + MARGIN)
    assert np.allclose(world.planning_upper[arm], model.upperPositionLimit[arm] - MARGIN)
    for index in world.locked_q:  # the fingers, locked at their open (upper) limit
        assert world.planning_upper[index] == model.upperPositionLimit[index]
    assert np.all(world.lower[arm] >= world.planning_lower[arm])  # sampling inside them too
    assert np.all(world.upper[arm] <= world.planning_upper[arm])


def test_margin_gives_way_to_an_initial_configuration_near_a_limit(world, tmp_path):
    lower = world.model.lowerPositionLimit[world.joint_q_index("left", "panda_joint6")]
    start = f"{lower + 0.01:.6f}"
    text = FLIP.read_text().replace("panda_joint6: 1.5707963267948966,\n             panda_joint7",
                                    f"panda_joint6: {start},\n             panda_joint7", 1)
    assert start in text
    spec = tmp_path / "flip.yaml"
    spec.write_text(text)
    near = build_world(spec)
    i = near.joint_q_index("left", "panda_joint6")
    assert np.isclose(near.planning_lower[i], float(start))  # 0.01 from the limit, not the margin
    assert near.initial_configuration()[i] >= near.planning_lower[i]


def test_projection_stays_inside_the_margin(world):
    """Newton projections of random samples onto the hand-change grasp state keep every arm joint at
    least the margin off its limits (with the model's limits, some end within it)."""
    graph = build_graph(world, prune=False)
    state = graph.states["left/gripper grasps box/top_y : right/gripper grasps box/bottom_y"]
    rng = np.random.default_rng(0)
    kept, loose = Projector(world), Projector(world, keep_margin=False)
    inside, outside = [], []
    for _ in range(40):
        q0 = world.random_configuration(rng)
        q0[_arm_q(world)] = rng.uniform(world.model.lowerPositionLimit[_arm_q(world)],
                                        world.model.upperPositionLimit[_arm_q(world)])
        for projector, out in ((kept, inside), (loose, outside)):
            result = projector.project(q0, state.constraints)
            if result.success:
                out.append(result.q)
    assert len(inside) >= 10
    assert _margins(world, np.array(inside)).min() >= MARGIN - 1e-9
    assert _margins(world, np.array(outside)).min() < MARGIN


def test_box_flip_plan_keeps_the_margin(tmp_path):
    """Seed 8's plan (its hand change had the right arm's joint 4 at its limit before)."""
    from taskc.plan.planner import plan_spec

    outcome = plan_spec(FLIP, tmp_path / "plan.json", seed=8)
    assert outcome.success
    qs = np.concatenate([np.array(segment.q) for segment in outcome.plan.segments])
    assert _margins(outcome.planner.world, qs).min() >= MARGIN - 1e-6
