"""Oracle for open_lid: grasp the knob top-down, lift the lid clear, set it on free table.

The knob is round, so the analytic candidates are top-down grasps across it at several
closing directions, ranked by the paper's cost. The put-down spot is chosen on a ring
around the pot, inside the comfortable reach and clear of every distractor, from the
live poses after the lift; the lid is carried level until it is over its spot, then lowered
(see `put_down`).
"""

from __future__ import annotations

import numpy as np
import sapien

from roboreel.oracles.base import SOLVERS, OracleFailure
from roboreel.oracles.grasps import DOWN, Grasp, grasp_pose
from roboreel.oracles.planner import GRIPPER_CLOSED, GRIPPER_OPEN, hold_actions
from roboreel.oracles.templates import choose_grasp, lift, move, pick
from roboreel.tasks.base import ROBOT_BASE

REACH = (0.35, 0.70)  # m from the robot base in xy where the Panda sets things down easily
TABLE_AREA = ((-0.3, 0.2), (-0.25, 0.25))  # x, y: on the table and in every camera's view


def knob_candidates(lid_pose: sapien.Pose, top_height: float, depth: float, n: int = 8) -> list[Grasp]:
    """Top-down grasps across a round knob whose top is `top_height` above the lid's origin.

    Args:
        lid_pose: the lid's pose (world).
        top_height: height of the knob's top above the lid's origin, along the lid's z.
        depth: how far below the knob's top the TCP goes.
        n: closing directions over half a turn (a parallel gripper is symmetric).
    """
    top = lid_pose * sapien.Pose(p=[0.0, 0.0, top_height - depth])
    out = []
    for th in np.linspace(0.0, np.pi, n, endpoint=False):
        closing = np.array([np.cos(th), np.sin(th), 0.0])
        out.append(Grasp(grasp_pose(DOWN, closing, top.p), DOWN, closing, 0.0))
    return out


def free_spots(env, distance: float, clearance: float = 0.03, n: int = 24) -> list[np.ndarray]:
    """xy spots on the table `distance` from the pot's axis, reachable and clear of distractors.

    Sorted by distance from the middle of `REACH` (most room for the arm) first.
    """
    pot = env.pot.pose.sp.p[:2]
    base = np.asarray(ROBOT_BASE[:2])
    lid_r = env.lid_spec.footprint_radius
    others = [(d.entity.pose.sp.p[:2], d.spec.footprint_radius) for d in getattr(env, "distractors", [])]
    (x0, x1), (y0, y1) = TABLE_AREA
    spots = []
    for th in np.linspace(0.0, 2 * np.pi, n, endpoint=False):
        p = pot + distance * np.array([np.cos(th), np.sin(th)])
        r = np.linalg.norm(p - base)
        if not (x0 <= p[0] <= x1 and y0 <= p[1] <= y1 and REACH[0] <= r <= REACH[1]):
            continue
        if all(np.linalg.norm(p - q) >= lid_r + rq + clearance for q, rq in others):
            spots.append((abs(r - np.mean(REACH)), p))
    return [p for _, p in sorted(spots, key=lambda t: t[0])]


def place_target(env, planner, distance: float, drop_height: float) -> np.ndarray:
    """The TCP position that sets the held lid down on the best free spot it can reach."""
    tcp, lid = env.agent.tcp.pose.sp, env.lid.pose.sp
    offset = np.r_[tcp.p[:2] - lid.p[:2], env.lid_spec.rest_z + drop_height + (tcp.p[2] - lid.p[2])]
    for spot in free_spots(env, distance):
        target = np.r_[spot, 0.0] + offset
        if planner.ik(sapien.Pose(p=target, q=tcp.q)) is not None:
            return target
    raise OracleFailure("no free, reachable spot on the table for the lid")


def put_down(env, planner, target_p, pre_height: float = 0.08, release_steps: int = 8):
    """Level transport, a straight descent, the drop and the retreat, with RRT fallbacks.

    The transport keeps the lift's height until the lid is over its spot: a straight line
    from above the pot down to the pre-place pose brings the lid's rim below the pot's rim
    before it has cleared it (ND entry 181 and WD entry 180 knocked the pot off the table).
    `templates.place` lowers by screw motion only; beside the pot, at the edge of the
    workspace, that straight line occasionally leaves the joint limits although both of its
    ends have IK solutions, and RRT-Connect then still finds the way.
    """
    tcp = env.agent.tcp.pose.sp
    target_p, q = np.asarray(target_p), tcp.q
    level = np.r_[target_p[:2], max(tcp.p[2], target_p[2] + pre_height)]
    yield move(planner, sapien.Pose(p=level, q=q), GRIPPER_CLOSED, "transport")
    yield move(planner, sapien.Pose(p=target_p + [0, 0, pre_height], q=q), GRIPPER_CLOSED, "lower")
    yield move(planner, sapien.Pose(p=np.asarray(target_p), q=q), GRIPPER_CLOSED, "pre-place")
    yield hold_actions(planner.qpos(), GRIPPER_OPEN, release_steps)
    tcp = env.agent.tcp.pose.sp
    yield move(planner, sapien.Pose(p=tcp.p + [0, 0, pre_height], q=tcp.q), GRIPPER_OPEN, "retreat")


@SOLVERS.register("open_lid")
def solve(env, planner, depth: float = 0.009, lift_by: float = 0.10, drop_height: float = 0.005,
          spot_gap: float = 0.04):
    """Pick the lid by its knob, lift it off the pot, put it down on free table beside it.

    Args:
        env: the unwrapped open_lid env.
        planner: its `PandaPlanner`.
        depth: TCP depth below the knob's top when grasping (m).
        lift_by: lift height after the grasp (m).
        drop_height: gap between the lid's bottom and the table at release (m).
        spot_gap: free space between the lid's and the pot's footprints at the spot (m).
    """
    lid = env.lid.pose.sp
    grasp = choose_grasp(env, planner, knob_candidates(lid, env.lid_spec.half_size[2], depth))
    yield from pick(env, planner, grasp)
    yield from lift(env, planner, lift_by)
    # From the live poses: the lid may have turned or slipped in the hand during the lift.
    distance = env.pot_radius + env.lid_spec.footprint_radius + spot_gap
    yield from put_down(env, planner, place_target(env, planner, distance, drop_height))


solve.revision = 2  # 2: the lid is carried level over its spot before it is lowered (the pot stays put)
