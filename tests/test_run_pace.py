"""Re-timing a segment whose relative-pose references move too fast for visual servoing."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pinocchio as pin

from taskc.control.bundle import SegmentData
from taskc.run.control import Pace, slowed, time_stretch

RATE = 500.0


def _segment(distance_m: float, angle_rad: float, duration_s: float) -> SegmentData:
    """A reference moving ``distance_m`` along x and turning ``angle_rad`` about z in ``duration_s``."""
    t = np.arange(0.0, duration_s + 1e-12, 1.0 / RATE)
    s = t / t[-1]
    poses = [pin.SE3ToXYZQUAT(pin.SE3(pin.exp3(np.array([0, 0, a])), np.array([d, 0, 0])))
             for d, a in zip(distance_m * s, angle_rad * s, strict=True)]
    q = np.column_stack([s, -s])
    return SegmentData({"t": t, "q": q, "task1__T_a_b": np.array(poses), "posture__r": q * 2})


TASK = SimpleNamespace(reference=SimpleNamespace(key="task1__T_a_b"))
PACE = Pace(speed_m_s=0.1, angular_speed_rad_s=1.0, max_stretch=8)


def test_a_fast_reference_is_slowed_to_the_pace_and_a_slow_one_is_not():
    assert time_stretch(_segment(0.03, 0.0, 0.1), [TASK], PACE) == 3  # 0.3 m/s against 0.1 m/s
    assert time_stretch(_segment(0.0, 0.5, 0.1), [TASK], PACE) == 5  # 5 rad/s against 1 rad/s
    assert time_stretch(_segment(0.08, 0.0, 0.1), [TASK], PACE) == 8  # 8 is the largest slow-down
    assert time_stretch(_segment(0.02, 0.1, 1.0), [TASK], PACE) == 1
    assert time_stretch(_segment(0.3, 0.0, 0.1), [], PACE) == 1  # nothing to servo: as planned


def test_slowed_arrays_are_the_same_path_at_the_same_control_rate():
    data = _segment(0.03, 0.4, 0.1)
    factor = time_stretch(data, [TASK], PACE)
    assert factor == 4  # 4 rad/s against 1 rad/s (and 0.3 m/s against 0.1 m/s)
    slow = slowed(data, factor)
    n = len(data.t)
    assert len(slow.t) == factor * (n - 1) + 1
    np.testing.assert_allclose(np.diff(slow.t), 1.0 / RATE, atol=1e-12)
    np.testing.assert_allclose(slow.t[-1], factor * data.t[-1], atol=1e-12)
    poses = slow.array("task1__T_a_b")
    np.testing.assert_allclose(poses[::factor], data.array("task1__T_a_b"), atol=1e-12)  # through every tick
    np.testing.assert_allclose(np.linalg.norm(poses[:, 3:], axis=1), 1.0, atol=1e-12)
    middle = pin.XYZQUATToSE3(poses[1])  # a quarter of the way from tick 0 to tick 1
    first, second = (pin.XYZQUATToSE3(p) for p in data.array("task1__T_a_b")[:2])
    step = (second.translation - first.translation) / factor
    np.testing.assert_allclose(middle.translation, first.translation + step, atol=1e-12)
    posture = data.array("posture__r")
    np.testing.assert_allclose(slow.array("posture__r")[1], posture[0] * 3 / 4 + posture[1] / 4, atol=1e-12)
    np.testing.assert_array_equal(slow.q[:factor], data.q[[0] * factor])  # planned configurations, held
    quaternions = poses[:, 3:]
    turn = 2 * np.arccos(np.abs(np.sum(quaternions[1:] * quaternions[:-1], axis=1)).clip(0, 1))
    assert turn.max() * RATE <= PACE.angular_speed_rad_s * 1.001  # at the pace (up to the lerp)
