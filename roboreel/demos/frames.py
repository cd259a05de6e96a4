"""Which demo frames a video-conditioned policy sees; shared by every video policy.

Two rules, from the paper's appendix on the video-conditioned pi0.5:

* uniform: ``n`` frames evenly spaced over the whole video (32 in the paper).
* keyframes (BPP-inspired): every annotated keyframe that fits the budget, the remaining
  slots drawn from the other frames with weight ``1 / (d(i) + eps)``, ``d(i)`` being the
  distance from frame ``i`` to its nearest keyframe.

Both always return exactly ``n`` sorted indices so the token budget is fixed
(``n x 16`` tokens in the paper).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np


def uniform_indices(num_frames: int, n: int) -> np.ndarray:
    """``n`` frame indices evenly spaced over ``[0, num_frames - 1]``, both ends included.

    Index ``i`` is ``i * (num_frames - 1) / (n - 1)`` rounded half up, computed in exact
    integer arithmetic: ``uniform_indices(100, 5)`` is ``[0, 25, 50, 74, 99]``
    (24.75 -> 25, 49.5 -> 50, 74.25 -> 74). ``n == 1`` gives ``[0]``.

    When ``num_frames < n`` the same formula repeats frames (nearest-frame resampling, each
    frame at least once, in order): ``uniform_indices(3, 5)`` is ``[0, 1, 1, 2, 2]``.
    When ``num_frames >= n`` the indices are distinct.

    Args:
        num_frames: frames in the video (>= 1).
        n: frames wanted (>= 0).

    Returns:
        (n,) int64, non-decreasing.
    """
    if num_frames < 1 or n < 0:
        raise ValueError(f"need num_frames >= 1 and n >= 0, got {num_frames}, {n}")
    if n <= 1:
        return np.zeros(n, dtype=np.int64)
    i = np.arange(n, dtype=np.int64)
    # floor(i * (T - 1) / (n - 1) + 1/2) without floating point.
    return (2 * i * (num_frames - 1) + (n - 1)) // (2 * (n - 1))


def clean_keyframes(keyframes: Iterable[int], num_frames: int) -> np.ndarray:
    """Sorted unique keyframes as int64; ValueError naming any outside the video."""
    k = np.unique(np.asarray(list(keyframes), dtype=np.int64))
    bad = k[(k < 0) | (k >= num_frames)]
    if bad.size:
        raise ValueError(f"keyframes {bad.tolist()} outside [0, {num_frames - 1}]")
    return k


def keyframe_distance(num_frames: int, keyframes: Iterable[int]) -> np.ndarray:
    """``d(i) = min_j |i - j|`` over the keyframes, for every frame; (num_frames,) int64."""
    k = clean_keyframes(keyframes, num_frames)
    if k.size == 0:
        raise ValueError("keyframe distance needs at least one keyframe")
    frames = np.arange(num_frames)
    right = np.clip(np.searchsorted(k, frames), 0, k.size - 1)
    left = np.clip(right - 1, 0, k.size - 1)
    return np.minimum(np.abs(frames - k[left]), np.abs(frames - k[right]))


def keyframe_weights(num_frames: int, keyframes: Iterable[int], eps: float = 1.0) -> np.ndarray:
    """Sampling probability of every frame for the non-keyframe slots.

    ``w_i = 1 / (d(i) + eps)`` normalised over the non-keyframe frames; keyframes get 0
    (they are always taken, never drawn).

    Returns:
        (num_frames,) float64 summing to 1 (all zeros when every frame is a keyframe).
    """
    if eps <= 0:
        raise ValueError(f"eps must be > 0, got {eps}")
    d = keyframe_distance(num_frames, keyframes)
    w = np.where(d == 0, 0.0, 1.0 / (d + eps))
    total = w.sum()
    return w / total if total > 0 else w


def keyframe_indices(
    num_frames: int,
    n: int,
    keyframes: Iterable[int],
    eps: float = 1.0,
    seed: int | np.random.Generator | None = 0,
) -> np.ndarray:
    """``n`` frame indices around annotated keyframes (the paper's BPP sampling).

    Rules, in order:

    1. ``num_frames <= n``: every frame is taken, repeated as `uniform_indices` does
       (so every keyframe is in).
    2. No keyframes: `uniform_indices` (the rule is undefined without keyframes).
    3. At least ``n`` keyframes: ``n`` of them, evenly spaced over the sorted keyframes
       (the paper keeps all keyframes only "whenever they fit").
    4. Otherwise: all keyframes, plus ``n - len(keyframes)`` distinct non-keyframe frames
       drawn without replacement with probability ``1 / (d(i) + eps)`` (`keyframe_weights`).

    Args:
        num_frames: frames in the video.
        n: frames wanted.
        keyframes: annotated keyframe indices (any order, repeats ignored).
        eps: the paper's epsilon; keyframes are never drawn, so ``d >= 1`` for candidates
            and eps only sets how sharply the weight falls off.
        seed: seed for ``np.random.default_rng``, or a Generator (e.g. one per epoch).

    Returns:
        (n,) int64, sorted; distinct unless rule 1 applies.
    """
    k = clean_keyframes(keyframes, num_frames)
    if num_frames <= n or k.size == 0:
        return uniform_indices(num_frames, n)
    if k.size >= n:
        return k[uniform_indices(k.size, n)]
    rng = np.random.default_rng(seed)
    p = keyframe_weights(num_frames, k, eps)
    drawn = rng.choice(num_frames, size=n - k.size, replace=False, p=p)
    return np.sort(np.concatenate([k, drawn])).astype(np.int64)
