"""Timing a piece of dense points (taskc.plan.dense_timing, taskc.plan.timing.time_piece): slowed
down only where its points need it, within the limits `taskc check` tests."""

from __future__ import annotations

import numpy as np
import pytest

from taskc.plan.timing import (
    Profile,
    _peak_rates,
    consistency_ratios,
    joint_limits,
    time_parameter,
    time_piece,
)


def _within_checked_limits(world, piece, vmax, amax):
    limited = np.isfinite(vmax)
    assert np.all(np.abs(piece.vs[:, limited]) <= vmax[limited] * (1 + 1e-9))
    acc = np.diff(piece.vs[:, limited], axis=0) / np.diff(piece.times)[:, None]
    assert np.all(np.abs(acc) <= amax[limited] * (1 + 1e-9))
    assert np.all(consistency_ratios(world.model, piece.times, piece.qs, piece.vs, vmax) <= 1 + 1e-9)
    assert np.allclose(piece.vs[[0, -1]], 0.0)


@pytest.fixture(scope="module")
def jittery_piece(pick_place_world):
    """A 1 rad motion of joint 1 in 101 dense points, one of them 3 mrad off in joint 2 (what a
    projection's jitter looks like), at the planner's uniform parameter."""
    world = pick_place_world
    q0 = world.initial_configuration()
    j1, j2 = world.joint_q_index("panda", "panda_joint1"), world.joint_q_index("panda", "panda_joint2")
    qs = []
    for k in range(101):
        q = q0.copy()
        q[j1] += k / 100
        qs.append(q)
    qs[60][j2] += 3e-3
    return world, qs, np.linspace(0.0, 1.0, 101)


def test_a_jitter_slows_the_piece_down_only_where_it_is(jittery_piece):
    world, qs, ss = jittery_piece
    vmax, amax = joint_limits(world)
    piece = time_piece(world, None, qs, ss, vmax, amax)
    _within_checked_limits(world, piece, vmax, amax)
    straight = Profile(*_peak_rates(world.model, [qs[0], qs[-1]], [0.0, 1.0], vmax, amax)).duration
    # one trapezoid over the whole piece, slowed down uniformly to the jitter, took 4.4x the straight line
    assert piece.duration < 2.0 * straight


def test_a_smooth_piece_takes_its_straight_line_time(jittery_piece):
    world, qs, ss = jittery_piece
    vmax, amax = joint_limits(world)
    qs = [q.copy() for q in qs]
    qs[60] = 0.5 * (qs[59] + qs[61])
    piece = time_piece(world, None, qs, ss, vmax, amax)
    _within_checked_limits(world, piece, vmax, amax)
    straight = Profile(*_peak_rates(world.model, [qs[0], qs[-1]], [0.0, 1.0], vmax, amax)).duration
    assert piece.duration == pytest.approx(straight, rel=0.03)


def test_the_time_parameter_follows_the_motion_not_the_planner_parameter(jittery_piece):
    """A projection that lags and catches up: the last step is 0.1 rad at a 1e-4 parameter step."""
    world, qs, _ = jittery_piece
    vmax, _ = joint_limits(world)
    qs = qs[:91] + [qs[-1]]  # 90 steps of 0.01 rad, then one of 0.1 rad
    ss = np.concatenate([np.linspace(0.0, 0.9999, 91), [1.0]])
    s = time_parameter(world.model, qs, ss, vmax)
    assert s[0] == 0.0 and s[-1] == 1.0
    assert np.diff(s)[-1] == pytest.approx(10 * np.diff(s)[0], rel=1e-6)
    # a straight piece keeps the planner's parameter
    assert np.array_equal(time_parameter(world.model, [qs[0], qs[-1]], [0.0, 1.0], vmax), [0.0, 1.0])


def test_samples_stay_within_the_joint_limits_when_the_points_pass_them_by_a_hair(jittery_piece):
    """TALOS seed 17: the search's projected points lay 1.8e-6 rad past torso_2's limit."""
    world, qs, ss = jittery_piece
    vmax, amax = joint_limits(world)
    j2 = world.joint_q_index("panda", "panda_joint2")
    upper = world.model.upperPositionLimit[j2]
    qs = [q.copy() for q in qs]
    for k, q in enumerate(qs):
        q[j2] = upper + (0.0 if k in (0, len(qs) - 1) else 2e-6)
    piece = time_piece(world, None, qs, ss, vmax, amax)
    assert all(world.within_limits(q, 1e-9) for q in piece.qs)
