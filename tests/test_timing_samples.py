"""Sample times of a timed piece stay strictly increasing once written to a plan file."""

from __future__ import annotations

import numpy as np

from taskc.plan.artifact import rounded
from taskc.plan.timing import joint_limits, time_piece


def test_short_moves_with_triangle_profiles_have_distinct_sample_times(pick_place_world):
    world = pick_place_world
    vmax, amax = joint_limits(world)
    q0 = world.initial_configuration()
    # Short moves give triangle profiles (two coinciding switch times), long ones trapezoids; some of
    # these steps put a switch within one ulp of a grid time (the bug this guards against).
    for step in np.linspace(1e-3, 1.0, 200):
        q1 = q0.copy()
        q1[world.joint_q_index("panda", "panda_joint1")] += step
        piece = time_piece(world, None, [q0, q1], [0.0, 1.0], vmax, amax)
        times = np.array(rounded(piece.times.tolist()))
        assert np.all(np.diff(times) > 0), (step, times)
        assert times[-1] == rounded(piece.duration)
        np.testing.assert_array_equal(piece.qs[-1], q1)
