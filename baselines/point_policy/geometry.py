"""PointPolicy's geometry: the gripper's keypoints and the rigid fit that turns points into a pose.

PointPolicy predicts where the end-effector's keypoints go next; the robot's action is the
pose that carries the gripper's canonical points onto the prediction. The public design puts
9 points on the gripper; here they are fixed in the TCP frame (ManiSkill's Panda convention:
z along the approach, y along the closing axis): the TCP, a point 4 cm up the approach axis
(the hand), one on the hand's back, and on each finger the pad's tip, middle and root, the
fingers `opening` apart. The finger points move with the opening,
so the gripper command is read from their spread.

`rigid_fit` is the least-squares rotation and translation between two point sets (Kabsch /
Umeyama by SVD, no scale). A reflection (det = -1) is not a pose: the fit says so, and the
caller counts it (`policy_info`) and keeps its previous target.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NUM_POINTS = 9
HAND_UP = 0.04          # m up the approach axis from the TCP: the hand
BACK_HALF = 0.03        # m off the fingers' plane, on the hand's back
PAD_DEPTHS = (0.0, -0.01, -0.02)  # m along the approach from the TCP: tip, middle, root of a pad
MAX_OPENING = 0.08


def gripper_points(opening: float) -> np.ndarray:
    """The 9 canonical gripper points (9, 3) in the TCP frame, the fingers `opening` (m) apart.

    TCP, hand, one point on the hand's back (off the fingers' plane: with the fingers shut the
    other points are collinear and would not fix the turn about the approach axis), then the
    tip, middle and root of the left pad and of the right pad.
    """
    half = float(np.clip(opening, 0.0, MAX_OPENING)) / 2
    pts = [(0.0, 0.0, 0.0), (0.0, 0.0, -HAND_UP), (BACK_HALF, 0.0, -HAND_UP)]
    for side in (1.0, -1.0):
        pts += [(0.0, side * half, z) for z in PAD_DEPTHS]
    return np.asarray(pts, dtype=np.float64)


def points_in_world(rotation: np.ndarray, translation: np.ndarray, opening: float) -> np.ndarray:
    """The gripper's 9 points (9, 3) in the world for a TCP pose (R, t) and an opening."""
    return gripper_points(opening) @ np.asarray(rotation).T + np.asarray(translation)


def opening_of(points: np.ndarray) -> float:
    """The fingers' opening read from the 9 points: the spread of the paired pad points."""
    p = np.asarray(points, dtype=np.float64)
    spread = [np.linalg.norm(p[3 + k] - p[6 + k]) for k in range(3)]
    return float(np.clip(np.mean(spread), 0.0, MAX_OPENING))


@dataclass(frozen=True)
class RigidFit:
    """The pose carrying `src` onto `dst`: dst ~ src @ rotation.T + translation.

    Attributes:
        rotation: (3, 3), a proper rotation unless `reflected`.
        translation: (3,).
        rms: root-mean-square residual (m).
        reflected: the best orthogonal fit was a reflection and the best proper one misses by
            more than the tolerance (the points are a mirror image of the canonical set, not
            a rigid motion of it); `rotation` is then the best proper rotation.
    """

    rotation: np.ndarray
    translation: np.ndarray
    rms: float
    reflected: bool


def rigid_fit(src: np.ndarray, dst: np.ndarray, reflect_tol: float = 0.005) -> RigidFit:
    """Least-squares rigid motion from `src` (N, 3) to `dst` (N, 3), N >= 3, by SVD.

    `reflect_tol` (m): the residual above which a fit that needed its det fixed is a reflection.
    """
    src, dst = np.asarray(src, dtype=np.float64), np.asarray(dst, dtype=np.float64)
    if src.shape != dst.shape or src.ndim != 2 or src.shape[1] != 3 or len(src) < 3:
        raise ValueError(f"rigid_fit needs two (N, 3) point sets with N >= 3; got {src.shape} and {dst.shape}")
    mu_s, mu_d = src.mean(0), dst.mean(0)
    u, _, vt = np.linalg.svd((src - mu_s).T @ (dst - mu_d))
    flip = bool(np.linalg.det(vt.T @ u.T) < 0)
    fix = np.diag([1.0, 1.0, -1.0 if flip else 1.0])
    rotation = vt.T @ fix @ u.T
    translation = mu_d - mu_s @ rotation.T
    residual = dst - (src @ rotation.T + translation)
    rms = float(np.sqrt((residual ** 2).sum(1).mean()))
    # A (nearly) planar set, the fingers shut, leaves its normal free: the proper rotation then
    # fits as well, and only a flip that leaves points `reflect_tol` off is a reflection.
    return RigidFit(rotation, translation, rms, flip and rms > reflect_tol)


def tcp_target(predicted: np.ndarray) -> tuple[RigidFit, float]:
    """The TCP pose and the opening whose gripper points best match 9 predicted points."""
    opening = opening_of(predicted)
    return rigid_fit(gripper_points(opening), predicted), opening
