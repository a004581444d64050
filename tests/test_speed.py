"""motion.speed.joint_speed: the one joint speed (the speed-based range, brush figures, the
time stretch and the contact detector's smoothed speed)."""

from __future__ import annotations

import numpy as np
import pytest

from sketchimo_cli.motion.speed import joint_speed


def test_central_inside_one_sided_at_the_ends():
    pts = np.array([[0.0, 0, 0], [1, 0, 0], [3, 0, 0], [6, 0, 0], [10, 0, 0]])
    np.testing.assert_allclose(joint_speed(pts, 0.5), [2.0, 3.0, 5.0, 7.0, 8.0])
    assert joint_speed(pts[:1], 0.5).tolist() == [0.0]


def test_smoothing_is_a_moving_average_with_the_ends_repeated():
    pts = np.array([[0.0, 0, 0], [1, 0, 0], [3, 0, 0], [6, 0, 0], [10, 0, 0]])
    raw = joint_speed(pts, 1.0)                        # [1, 1.5, 2.5, 3.5, 4]
    smooth = joint_speed(pts, 1.0, smooth_s=1.0)       # one frame either side
    padded = np.concatenate([[raw[0]], raw, [raw[-1]]])
    np.testing.assert_allclose(smooth, (padded[:-2] + padded[1:-1] + padded[2:]) / 3)
    assert joint_speed(pts, 1.0, smooth_s=0.5).tolist() == raw.tolist()  # under a frame


def test_several_joints_at_once_are_each_joint_alone():
    rng = np.random.default_rng(3)
    many = rng.normal(size=(40, 4, 3))
    together = joint_speed(many, 1 / 30, smooth_s=0.1)
    assert together.shape == (40, 4)
    for j in range(4):
        np.testing.assert_array_equal(together[:, j], joint_speed(many[:, j], 1 / 30, 0.1))


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_frame_time_raises(bad):
    with pytest.raises(ValueError, match="frame_time must be a finite number > 0"):
        joint_speed(np.zeros((3, 3)), bad)
