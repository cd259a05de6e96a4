"""PointPolicy's geometry: the rigid fit recovers a pose from points; reflections are refused."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from baselines.point_policy.geometry import (
    NUM_POINTS,
    gripper_points,
    opening_of,
    points_in_world,
    rigid_fit,
    tcp_target,
)


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("opening", [0.0, 0.03, 0.08])
def test_the_fit_recovers_a_known_pose_below_a_millimetre(seed, opening):
    rng = np.random.default_rng(seed)
    rot = Rotation.random(random_state=seed).as_matrix()
    t = rng.uniform(-0.5, 0.5, 3)
    fit, found = tcp_target(points_in_world(rot, t, opening))
    assert gripper_points(opening).shape == (NUM_POINTS, 3)
    assert not fit.reflected and fit.rms < 1e-9 and found == pytest.approx(opening, abs=1e-9)
    moved = points_in_world(fit.rotation, fit.translation, found) - points_in_world(rot, t, opening)
    assert np.linalg.norm(moved, axis=1).max() < 1e-3
    assert np.linalg.norm(fit.translation - t) < 1e-3 and np.allclose(fit.rotation, rot, atol=1e-6)


def test_a_mirrored_point_set_is_flagged_as_a_reflection():
    src = gripper_points(0.05)
    fit = rigid_fit(src, src * np.array([1.0, 1.0, -1.0]) + [0.1, 0.0, 0.3])
    assert fit.reflected and np.linalg.det(fit.rotation) == pytest.approx(1.0) and fit.rms > 1e-3


def test_noise_moves_the_fit_little_and_bad_shapes_are_refused():
    rng = np.random.default_rng(0)
    rot, t = Rotation.from_euler("xyz", [3.0, 0.2, -1.0]).as_matrix(), np.array([0.3, -0.1, 0.2])
    noisy = points_in_world(rot, t, 0.04) + rng.normal(0, 0.001, (NUM_POINTS, 3))
    fit = rigid_fit(gripper_points(0.04), noisy)
    assert np.linalg.norm(fit.translation - t) < 0.002 and fit.rms < 0.002
    assert opening_of(noisy) == pytest.approx(0.04, abs=0.003)
    with pytest.raises(ValueError, match="N >= 3"):
        rigid_fit(np.zeros((2, 3)), np.zeros((2, 3)))
