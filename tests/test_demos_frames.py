"""Frame selection: uniform and BPP keyframe sampling, against hand-computed indices."""

from __future__ import annotations

import numpy as np
import pytest

from roboreel.demos import keyframe_distance, keyframe_indices, keyframe_weights, uniform_indices


def test_uniform_hand_computed():
    # i * (T - 1) / (n - 1), rounded half up.
    assert uniform_indices(100, 5).tolist() == [0, 25, 50, 74, 99]  # 0, 24.75, 49.5, 74.25, 99
    assert uniform_indices(11, 4).tolist() == [0, 3, 7, 10]  # 0, 3.33, 6.67, 10
    assert uniform_indices(10, 4).tolist() == [0, 3, 6, 9]
    assert uniform_indices(2, 4).tolist() == [0, 0, 1, 1]  # 0, 0.33, 0.67, 1
    assert uniform_indices(3, 5).tolist() == [0, 1, 1, 2, 2]  # 0, 0.5, 1, 1.5, 2
    assert uniform_indices(1, 3).tolist() == [0, 0, 0]
    assert uniform_indices(50, 1).tolist() == [0]
    assert uniform_indices(50, 0).tolist() == []
    with pytest.raises(ValueError):
        uniform_indices(0, 3)


def test_uniform_properties():
    for t in range(1, 70):
        for n in (1, 2, 5, 32):
            idx = uniform_indices(t, n)
            assert len(idx) == n and idx[0] == 0 and np.all(np.diff(idx) >= 0)
            if n > 1:
                assert idx[-1] == t - 1
            if t >= n:
                assert len(set(idx.tolist())) == n  # distinct when the video is long enough
            else:
                assert set(idx.tolist()) == set(range(t))  # every frame at least once


def test_keyframe_weights_hand_computed():
    # T = 6, keyframe 2: d = [2, 1, 0, 1, 2, 3], w = 1 / (d + 1) with the keyframe at 0.
    assert keyframe_distance(6, [2]).tolist() == [2, 1, 0, 1, 2, 3]
    w = np.array([1 / 3, 1 / 2, 0, 1 / 2, 1 / 3, 1 / 4])
    assert np.allclose(keyframe_weights(6, [2], eps=1.0), w / w.sum())
    assert keyframe_distance(10, [7, 1]).tolist() == [1, 0, 1, 2, 3, 2, 1, 0, 1, 2]


def test_keyframe_rules():
    # More keyframes than slots: n of them, evenly over the sorted list (uniform(6, 3) = 0, 3, 5).
    assert keyframe_indices(100, 3, [50, 0, 10, 20, 30, 40]).tolist() == [0, 30, 50]
    assert keyframe_indices(100, 3, [10, 20, 30]).tolist() == [10, 20, 30]
    # A video no longer than the budget: every frame, as uniform does.
    assert keyframe_indices(4, 6, [2]).tolist() == uniform_indices(4, 6).tolist()
    # No keyframes: uniform.
    assert keyframe_indices(100, 5, []).tolist() == [0, 25, 50, 74, 99]
    with pytest.raises(ValueError, match=r"\[100\] outside \[0, 99\]"):
        keyframe_indices(100, 5, [3, 100])


def test_keyframe_sampling_includes_keyframes_and_is_seeded():
    keyframes = [5, 60, 61, 140]
    for seed in range(20):
        idx = keyframe_indices(150, 32, keyframes, seed=seed)
        assert len(idx) == 32 and len(set(idx.tolist())) == 32
        assert np.all(np.diff(idx) > 0) and set(keyframes) <= set(idx.tolist())
        assert idx.min() >= 0 and idx.max() < 150
    a = keyframe_indices(150, 32, keyframes, seed=7)
    assert a.tolist() == keyframe_indices(150, 32, keyframes, seed=7).tolist()
    assert any(
        keyframe_indices(150, 32, keyframes, seed=s).tolist() != a.tolist() for s in range(8, 12)
    )
    # A Generator is accepted (fresh draws per epoch in training).
    rng = np.random.default_rng(0)
    assert (
        keyframe_indices(150, 32, keyframes, seed=rng).tolist()
        != keyframe_indices(150, 32, keyframes, seed=rng).tolist()
    )


def test_frames_near_keyframes_are_chosen_more_often():
    counts = np.zeros(101)
    for seed in range(300):
        counts[keyframe_indices(101, 11, [50], seed=seed)] += 1
    assert counts[50] == 300
    d = np.abs(np.arange(101) - 50)
    near = counts[(d >= 1) & (d <= 3)].mean()
    far = counts[d >= 40].mean()
    # Weights 1/2..1/4 near vs 1/41..1/51 far: near frames must be picked several times as often.
    assert near > 4 * far
    assert counts[49] + counts[51] > counts[45] + counts[55] > counts[30] + counts[70]
