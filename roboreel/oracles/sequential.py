"""Sequential pick-and-place: one five-phase template per object, each planned live.

The long-horizon tasks (stack_cups, toys_in_basket, empty_basket) chain pick-and-place
sub-goals. Each sub-goal ranks analytic top-down grasps on the object's live pose
(`roboreel.oracles.grasps`, the paper's cost), then runs the template's phases
(`roboreel.oracles.templates`: pre-grasp, grasp, transport, pre-place, drop) with the
gripper opening as a parameter, so the fingers can be pre-shaped narrow inside a basket.
It puts the *object* (not the TCP) at a target: the TCP target is the object target plus
the object-to-TCP offset measured after the lift, so a grasp that closed off-centre still
lands the object where it should.

mplib here sees only the robot, not the scene, so the motions keep their own clearance:
long moves travel at the current height and then go straight down (`travel_to`); each is
a screw motion first, then a straight joint-space move to the nearest IK solution that
stays high, and RRT-Connect last (`move_far`).

Finger geometry (ManiSkill's Panda, measured from its collision shapes): the fingertips
reach `FINGERTIP_BELOW_TCP` below the TCP and the hand's underside is `HAND_ABOVE_TCP`
above it, so a top-down grasp keeps the TCP that far below the object's top for the palm
to clear it; across the fingers the hand is about 20 cm wide.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import sapien

from roboreel.oracles.base import OracleFailure
from roboreel.oracles.grasps import DOWN, Grasp, box_candidates, grasp_pose
from roboreel.oracles.planner import GRIPPER_CLOSED, GRIPPER_OPEN, hold_actions, path_actions
from roboreel.oracles.templates import choose_grasp, move
from roboreel.tasks.base import ROBOT_BASE

FINGERTIP_BELOW_TCP = 0.012
HAND_ABOVE_TCP = 0.034


def _pose(actor) -> sapien.Pose:
    return actor.pose.sp


def ring_candidates(center_xy, tcp_z: float, width: float, n_yaw: int = 12) -> list[Grasp]:
    """Top-down grasps on a body of revolution: the closing axis at `n_yaw` yaws over 180 deg.

    A cup has no preferred closing direction, so offering many lets the paper's cost pick
    the one that needs the least wrist rotation.
    """
    out = []
    for yaw in np.linspace(0.0, np.pi, n_yaw, endpoint=False):
        closing = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        centre = np.array([center_xy[0], center_xy[1], tcp_z])
        out.append(Grasp(grasp_pose(DOWN, closing, centre), DOWN, closing, width))
    return out


def box_top_candidates(actor, half_size, below_top: float) -> list[Grasp]:
    """Top-down grasps on an object's oriented bounding box, the TCP `below_top` under its top."""
    pose = _pose(actor)
    depth = min(below_top, 2 * half_size[2])
    return box_candidates(pose.p, pose.q, half_size, depth=depth, side=False)


def held_offset(env, actor) -> np.ndarray:
    """TCP position minus the held object's position (world frame, live)."""
    return env.agent.tcp.pose.sp.p - _pose(actor).p


def joint_path(planner, pose: sapien.Pose, min_z: float, step: float = 0.05) -> np.ndarray | None:
    """A straight joint-space path to the IK solution of `pose` nearest the current joints.

    Time-parametrized like mplib's own paths. None when there is no IK solution or the TCP
    would dip below `min_z` on the way (the planner does not see the scene's objects).
    """
    goal = planner.ik(pose)
    if goal is None:
        return None
    start = planner.qpos()[:7]
    n = int(np.ceil(np.abs(goal - start).max() / step)) + 2
    path = np.linspace(start, goal, n)
    mp = planner.planner
    ee = mp.link_name_2_idx[mp.move_group]
    base_z = float(planner.env.agent.robot.pose.sp.p[2])
    for q in path:
        mp.pinocchio_model.compute_forward_kinematics(mp.pad_qpos(q.copy()))
        if base_z + mp.pinocchio_model.get_link_pose(ee)[2] < min_z:
            return None
    return mp.TOPP(path, planner.dt)[1]


def move_far(planner, pose: sapien.Pose, gripper: float, what: str, dip: float = 0.03,
             max_steps: int = 150) -> np.ndarray:
    """Actions for a long move high above the scene (to a pre-grasp, a transport waypoint).

    A screw motion first (deterministic); when it fails, or crawls near a singularity for
    more than `max_steps`, a straight joint-space move to the nearest IK solution whose TCP
    stays at most `dip` below the lower of its two ends; RRT-Connect last (its goal can be
    any IK branch, often one that later screw motions cannot leave).
    """
    path = planner.screw(pose)
    if path is None or len(path) > max_steps:
        low = min(float(planner.env.agent.tcp.pose.sp.p[2]), float(pose.p[2]))
        path = joint_path(planner, pose, low - dip)
    if path is None:
        path = planner.rrt(pose)
    if path is None:
        raise OracleFailure(f"no path for phase {what!r}")
    return path_actions(path, gripper)


def travel_to(env, planner, pose: sapien.Pose, gripper: float, what: str) -> Iterator[np.ndarray]:
    """Reach `pose` from above: travel at the current height (if higher), then go straight down.

    A diagonal descent from above one object to the next could sweep the fingers through
    a stack or a rim on the way; the planner does not see the scene's objects.
    """
    tcp_z = float(env.agent.tcp.pose.sp.p[2])
    if tcp_z - pose.p[2] < 0.01:
        yield move_far(planner, pose, gripper, what)
        return
    above = sapien.Pose(p=[*pose.p[:2], tcp_z], q=pose.q)
    yield move_far(planner, above, gripper, f"{what} (travel)", dip=0.01)
    yield move(planner, pose, gripper, what, screw_only=True)


def gripper_for_width(width: float) -> float:
    """The normalized pd_joint_pos gripper target that opens the fingers `width` apart.

    ManiSkill's Panda maps [-1, 1] linearly to a finger position in [-0.01, 0.04] m.
    """
    return float(np.clip((width / 2 + 0.01) / 0.025 - 1.0, -1.0, 1.0))


def pick_up(env, planner, actor, candidates: list[Grasp], clear_z: float,
            opening: float = GRIPPER_OPEN, standoff: float = 0.06,
            close_steps: int = 12) -> Iterator[np.ndarray]:
    """The template's pick (pre-grasp, grasp, close), then lift the object's origin to `clear_z`.

    Returns (as the generator's value, `grasp = yield from pick_up(...)`) the chosen Grasp.

    `opening` pre-shapes the gripper (normalized target): a toy in a basket is grasped
    with the fingers opened only a little wider than the toy, so they miss the wall.

    Raises:
        OracleFailure: no reachable grasp, no path, or the gripper did not catch the object.
    """
    grasp = choose_grasp(env, planner, candidates)
    pre = sapien.Pose(p=grasp.pose.p - standoff * grasp.approach, q=grasp.pose.q)
    yield from travel_to(env, planner, pre, opening, "pre-grasp")
    descend = move(planner, grasp.pose, opening, "grasp", screw_only=True)
    yield descend
    # Close holding the path's end, not the joints reached: the PD arm lags the path by up
    # to a centimetre, and a grasp that closes high squeezes a round toy out of the fingers.
    yield hold_actions(descend[-1, :7], GRIPPER_CLOSED, close_steps)
    if not bool(env.agent.is_grasping(actor)[0]):
        raise OracleFailure(f"grasp missed {actor.name}")
    rise = max(0.02, clear_z - float(_pose(actor).p[2]))
    tcp = env.agent.tcp.pose.sp
    yield move_far(planner, sapien.Pose(p=tcp.p + [0, 0, rise], q=tcp.q), GRIPPER_CLOSED, "lift", dip=0.005)
    if not bool(env.agent.is_grasping(actor)[0]):
        raise OracleFailure(f"{actor.name} slipped during the lift")
    return grasp


def put_down(env, planner, actor, target_p, pre_height: float = 0.08, release: float = GRIPPER_OPEN,
             release_steps: int = 8, settle_steps: int = 0) -> Iterator[np.ndarray]:
    """The template's transport, pre-place and drop, aimed so the object's origin reaches `target_p`.

    The transport waypoint is `pre_height` straight above the target, so the last leg is
    a vertical screw motion (the object goes down into a cup or a basket, never sideways).
    With `settle_steps`, the arm holds the waypoint that long and the descent is re-aimed
    from the object's offset in the hand measured then: a held object can slide in the
    fingers during a fast transport (a cup by 7 mm on stack_cups ND entry 194), and the
    offset measured after the lift no longer holds. The gripper opens to `release`
    (normalized) and retreats straight up by `pre_height`.
    """
    tcp_target = np.asarray(target_p, float) + held_offset(env, actor)
    q = env.agent.tcp.pose.sp.q
    above = sapien.Pose(p=tcp_target + [0, 0, pre_height], q=q)
    transport = move_far(planner, above, GRIPPER_CLOSED, "transport")
    yield transport
    if settle_steps:
        yield hold_actions(transport[-1, :7], GRIPPER_CLOSED, settle_steps)
        tcp_target = np.asarray(target_p, float) + held_offset(env, actor)
    lower = move(planner, sapien.Pose(p=tcp_target, q=q), GRIPPER_CLOSED, "pre-place", screw_only=True)
    yield lower
    yield hold_actions(lower[-1, :7], release, release_steps)
    tcp = env.agent.tcp.pose.sp
    up = sapien.Pose(p=tcp.p + [0, 0, pre_height], q=tcp.q)
    yield move(planner, up, release, "retreat", screw_only=True)


def retreat_to(env, planner, height: float) -> Iterator[np.ndarray]:
    """Raise the open gripper straight up to TCP height `height` (if below it)."""
    tcp = env.agent.tcp.pose.sp
    if tcp.p[2] < height:
        yield move(planner, sapien.Pose(p=[*tcp.p[:2], height], q=tcp.q), GRIPPER_OPEN, "retreat", screw_only=True)


def free_table_spot(near_xy, ring_centre, ring_radii, avoid, radius: float,
                    region=((-0.28, 0.15), (-0.3, 0.3)), reach=(0.35, 0.72),
                    n_angles: int = 36) -> np.ndarray:
    """The clear table spot nearest `near_xy` on rings around `ring_centre`.

    Args:
        near_xy: prefer spots close to this point (the object's current xy: short carries).
        ring_centre: centre of the rings the spots lie on (the basket being emptied).
        ring_radii: radii of the candidate rings.
        avoid: (xy, radius) discs the object's footprint must not touch.
        radius: the object's footprint radius.
        region: ((x0, x1), (y0, y1)) of the table the spot must lie in (in view).
        reach: (min, max) xy distance of the spot from the robot's base: the Panda is slow
            and near singular at the edge of its reach.
        n_angles: spots per ring.

    Raises:
        OracleFailure: no clear spot.
    """
    (x0, x1), (y0, y1) = region
    best, best_d = None, np.inf
    for ring in ring_radii:
        for a in np.linspace(-np.pi, np.pi, n_angles, endpoint=False):
            p = np.asarray(ring_centre, float) + ring * np.array([np.cos(a), np.sin(a)])
            if not (x0 <= p[0] <= x1 and y0 <= p[1] <= y1):
                continue
            if not reach[0] <= np.linalg.norm(p - np.asarray(ROBOT_BASE[:2])) <= reach[1]:
                continue
            if any(np.linalg.norm(p - np.asarray(c)) < radius + r for c, r in avoid):
                continue
            d = float(np.linalg.norm(p - np.asarray(near_xy)))
            if d < best_d:
                best, best_d = p, d
    if best is None:
        raise OracleFailure("no free table spot to put the object on")
    return best
