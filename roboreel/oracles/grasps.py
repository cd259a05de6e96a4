"""Analytic grasp candidates and the paper's ranking cost.

GraspGen's weights cannot be had here, so candidates are generated from each object's
geometry: top-down and side antipodal grasps on a box (or the box that bounds a
primitive or mesh), within the gripper's opening. They are ranked by the paper's cost:
angular distance from the current TCP orientation, deviation from a top-down approach,
and joint displacement of the IK solution. `candidates_for` is the one generator; a
learned sampler replaces it by config (`oracle.grasp_generator`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sapien
from transforms3d.quaternions import mat2quat, quat2mat

MAX_OPENING = 0.08  # Panda fingers: 2 x 4 cm
DOWN = np.array([0.0, 0.0, -1.0])


@dataclass
class Grasp:
    """A TCP pose that closes the fingers across an object."""

    pose: sapien.Pose
    approach: np.ndarray
    closing: np.ndarray
    width: float


def grasp_pose(approach: np.ndarray, closing: np.ndarray, center: np.ndarray) -> sapien.Pose:
    """The Panda TCP pose with z along `approach` and y along `closing` (ManiSkill's convention)."""
    approach = approach / np.linalg.norm(approach)
    closing = closing - approach * (closing @ approach)
    closing /= np.linalg.norm(closing)
    ortho = np.cross(closing, approach)
    rot = np.stack([ortho, closing, approach], axis=1)
    return sapien.Pose(p=np.asarray(center, float), q=mat2quat(rot))


def box_candidates(center, quat, half_size, depth: float | None = None, side: bool = True) -> list[Grasp]:
    """Top-down (and optionally side) antipodal grasps on an oriented box.

    Args:
        center: box centre (world).
        quat: box orientation, wxyz.
        half_size: the box's half extents along its own axes.
        depth: how far below the top face the TCP goes for top-down grasps (None: to the
            box's centre height).
        side: also propose horizontal approaches through the box's side faces.
    """
    rot, hs, c = quat2mat(quat), np.asarray(half_size, float), np.asarray(center, float)
    up_axis = int(np.argmax(np.abs(rot.T @ np.array([0, 0, 1.0]))))
    horiz = [i for i in range(3) if i != up_axis]
    top_z = hs[up_axis] - (hs[up_axis] if depth is None else min(depth, 2 * hs[up_axis]))
    out = []
    for close_i in horiz:
        if 2 * hs[close_i] > MAX_OPENING:
            continue
        other = [i for i in horiz if i != close_i][0]
        for sign in (1.0, -1.0):
            closing = sign * rot[:, close_i]
            out.append(Grasp(grasp_pose(DOWN, closing, c + [0, 0, top_z]), DOWN, closing, 2 * hs[close_i]))
            if side:
                for s2 in (1.0, -1.0):
                    approach = s2 * rot[:, other]
                    out.append(Grasp(grasp_pose(approach, closing, c), approach, closing, 2 * hs[close_i]))
    return out


def _angle(q1, q2) -> float:
    d = abs(float(np.dot(q1, q2)))
    return 2.0 * np.arccos(min(1.0, d))


def rank_grasps(grasps: list[Grasp], tcp_q: np.ndarray, planner, weights=(1.0, 2.0, 0.5)) -> list[tuple[float, Grasp]]:
    """Sort reachable grasps by the paper's cost; unreachable ones (no IK) are dropped.

    A grasp and its 180-degree twin about the approach axis are the same grasp for a
    parallel gripper, so the angular term takes the nearer of the two.
    """
    scored = []
    q_now = planner.qpos()[:7]
    for g in grasps:
        flip = g.pose * sapien.Pose(q=[0, 0, 0, 1])
        pose = min((g.pose, flip), key=lambda p: _angle(p.q, tcp_q))
        sol = planner.ik(pose)
        if sol is None:
            continue
        cost = (weights[0] * _angle(pose.q, tcp_q)
                + weights[1] * np.arccos(np.clip(g.approach @ DOWN, -1, 1))
                + weights[2] * float(np.abs(sol - q_now).sum()))
        scored.append((cost, Grasp(pose, g.approach, g.closing, g.width)))
    scored.sort(key=lambda t: t[0])
    return scored
