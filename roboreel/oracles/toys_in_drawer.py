"""Oracle for toys_in_drawer: pick the toy, lower it into the drawer's open part, push the drawer in.

Sub-goals in order, each planned from the live state, following the five-phase
template (pre-grasp, grasp, transport, pre-place, drop): (1) the best-ranked analytic
top-down grasp on the toy's bounding box, picked and lifted; (2) carried over the
drawer's exposed part, turned so that the hand's long side runs across the drawer
(along it, the hand would hit the cabinet's front), lowered and released; (3) the
drawer pushed closed along its live joint axis (`push_drawer_closed`).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import sapien
from transforms3d.quaternions import quat2mat

from roboreel.oracles.articulated import (
    descend_onto,
    joint_axis,
    push_drawer_closed,
    screw_path,
    screw_to,
    top_down_q,
)
from roboreel.oracles.base import SOLVERS, OracleFailure
from roboreel.oracles.grasps import box_candidates
from roboreel.oracles.planner import GRIPPER_CLOSED, GRIPPER_OPEN, hold_actions, path_actions
from roboreel.oracles.templates import choose_grasp, lift


def drawer_drop_point(env, camera_clear: float = 0.075) -> np.ndarray:
    """World point on the drawer's floor where the toy goes down (live).

    The drawer's exposed interior runs from the inner face of its front panel to the
    cabinet's front (`front_x`, root frame). The point is on the drawer's centre line,
    between `camera_clear` from the cabinet's front (the wrist camera stands out 5-6 cm
    from the TCP) and a toy radius from the front panel.
    """
    extra = env.cabinet_spec.extra
    box = extra["drawer_inner_boxes"][env.drawer_link.name]
    centre, half = np.asarray(box["center"]), np.asarray(box["half_size"])
    root = env.cabinet.pose.sp
    link_in_root = root.inv() * env.drawer_link.pose.sp
    ends = [(link_in_root * sapien.Pose(p=list(centre + s * half * [1, 0, 0]))).p for s in (-1, 1)]
    exposed = extra["front_x"] - min(e[0] for e in ends)
    back = (camera_clear + max(camera_clear, exposed - env.toy_spec.footprint_radius)) / 2
    floor = extra["drawer_floor_z"][env.drawer_link.name]
    return (root * sapien.Pose(p=[extra["front_x"] - back, float(ends[0][1]), floor])).p


def _over_the_drawer(env, planner, toy_goal: np.ndarray, above: float):
    """(path, TCP orientation, TCP goal) to carry the held toy `above` over `toy_goal`.

    The hand points down with its long side across the drawer, turned whichever way is
    nearer its current orientation; where no screw motion reaches that, the other way;
    RRT-Connect to the first is the last resort.
    """
    tcp, toy = env.agent.tcp.pose.sp, env.toy.pose.sp
    toy_in_tcp = (tcp.inv() * toy).p
    across = top_down_q(joint_axis(env.drawer_joint), near=tcp.q)
    options = [across, (sapien.Pose(q=across) * sapien.Pose(q=[0, 0, 0, 1])).q]
    for q in options:
        goal = toy_goal - quat2mat(q) @ toy_in_tcp
        path = screw_path(planner, sapien.Pose(p=goal + [0.0, 0.0, above], q=q))
        if path is not None:
            return path, q, goal
    goal = toy_goal - quat2mat(across) @ toy_in_tcp
    path = planner.rrt(sapien.Pose(p=goal + [0.0, 0.0, above], q=across))
    if path is None:
        raise OracleFailure("no path for phase 'over the drawer'")
    return path, across, goal


def place_in_drawer(env, planner, above: float = 0.14, drop: float = 0.01) -> Iterator[np.ndarray]:
    """Carry the held toy over the drawer's exposed part, lower it onto the floor, release, rise."""
    toy_goal = drawer_drop_point(env) + [0.0, 0.0, env.toy_spec.rest_z + drop]
    path, q, tcp_goal = _over_the_drawer(env, planner, toy_goal, above)
    yield path_actions(path, GRIPPER_CLOSED)
    yield screw_to(planner, sapien.Pose(p=tcp_goal, q=q), GRIPPER_CLOSED, "into the drawer")
    yield hold_actions(planner.qpos(), GRIPPER_OPEN, 8)
    tcp = env.agent.tcp.pose.sp
    rise = sapien.Pose(p=tcp.p + [0.0, 0.0, above], q=tcp.q)
    yield screw_to(planner, rise, GRIPPER_OPEN, "out of the drawer")


def pick_toy(env, planner, standoff: float = 0.06, clearance: float = 0.10,
             lift_by: float = 0.15) -> Iterator[np.ndarray]:
    """Grasp the toy with the best-ranked top-down grasp and lift it.

    The fingers come down onto the pre-grasp from above the drawer's height: a straight
    line from the rest pose to the toy drags them across the open drawer's front and
    pulls the drawer out (measured).
    """
    pose = env.toy.pose.sp
    candidates = box_candidates(pose.p, pose.q, env.toy_spec.half_size, side=False)
    grasp = choose_grasp(env, planner, candidates)
    pre = sapien.Pose(p=grasp.pose.p - standoff * grasp.approach, q=grasp.pose.q)
    yield from descend_onto(env, planner, pre, GRIPPER_OPEN, clearance, "over the toy")
    yield screw_to(planner, grasp.pose, GRIPPER_OPEN, "grasp")
    yield hold_actions(planner.qpos(), GRIPPER_CLOSED, 12)
    yield from lift(env, planner, lift_by)


@SOLVERS.register("toys_in_drawer")
def solve(env, planner) -> Iterator[np.ndarray]:
    """Pick the panda toy, put it in the open drawer, push the drawer closed."""
    yield from pick_toy(env, planner)
    yield from place_in_drawer(env, planner)
    yield from push_drawer_closed(env, planner)


solve.revision = 2  # 2: the hand pitched so the fingertips lead; the drawer reaches its stop (strict)
