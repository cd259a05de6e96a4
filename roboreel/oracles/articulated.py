"""Waypoints along a live articulation's joint axis, shared by the articulated-task oracles.

The paper's articulated solvers read the joint axis from the live model and move the
end-effector along it with a fixed standoff. Here every quantity is read from the
simulator when a phase is planned: a joint's axis from `joint.get_global_pose()` (a
SAPIEN prismatic joint moves its child along its frame's x axis), points on a link from
the link's current pose. mplib plans here without the scene's obstacles, so the helpers
move through explicit waypoints above the contact instead of trusting a free-space plan.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import sapien
from transforms3d.quaternions import axangle2quat, qmult, quat2mat

from roboreel.oracles.base import OracleFailure
from roboreel.oracles.grasps import DOWN, grasp_pose
from roboreel.oracles.planner import GRIPPER_CLOSED, path_actions


def joint_axis(joint) -> np.ndarray:
    """Unit world vector along which `joint`'s position grows (live, single env)."""
    q = joint.get_global_pose().q[0].cpu().numpy()
    axis = quat2mat(q)[:, 0]
    return axis / np.linalg.norm(axis)


def joint_position(articulation, joint) -> float:
    """The current position of one of `articulation`'s active joints (single env)."""
    index = articulation.active_joints.index(joint)
    return float(articulation.get_qpos()[0, index])


def link_point(link, local) -> np.ndarray:
    """World position of a point given in `link`'s frame (live)."""
    return (link.pose.sp * sapien.Pose(p=[float(v) for v in local])).p


def top_down_q(forward: np.ndarray, near: np.ndarray | None = None) -> np.ndarray:
    """A pointing-down TCP orientation whose camera side (TCP +x) looks along `forward`.

    The fingers then close across `forward`. With `near` (a wxyz quaternion), the one of
    that orientation and its half turn about the vertical that is nearer `near` is
    returned instead: the half turn is often out of the wrist's joint range (measured:
    camera-away from the cabinet puts joint 7 at 2.7 of its 2.9 rad limit).
    """
    forward = np.asarray(forward, float) - DOWN * (np.asarray(forward, float) @ DOWN)
    q = grasp_pose(DOWN, np.cross(DOWN, forward), np.zeros(3)).q
    if near is None:
        return q
    flip = (sapien.Pose(q=q) * sapien.Pose(q=[0, 0, 0, 1])).q
    return max((q, flip), key=lambda c: abs(float(np.dot(c, near))))


def fingertips_lead(q: np.ndarray, push: np.ndarray, degrees: float) -> np.ndarray:
    """`q` pitched by `degrees` about the horizontal normal of `push`, its fingers tilted towards `push`.

    Pointing straight down, the hand's body and wrist camera sit above and 5-6 cm ahead of
    the fingertips, so they meet a vertical face before the fingers do; tilted forward the
    fingertips lead (measured on the drawer push: 30 degrees still stopped 1.5-2.7 cm short
    of the stop on entries 0-2, 40-50 degrees reached it on entries 0-19).
    """
    axis = np.cross([0.0, 0.0, 1.0], push)
    for sign in (1.0, -1.0):
        pitched = qmult(axangle2quat(axis, sign * np.deg2rad(degrees)), q)
        if quat2mat(pitched)[:, 2] @ push >= 0.0:
            return pitched
    raise AssertionError("unreachable: one of the two pitches tilts the fingers towards the push")


NUDGES = (0.0, 5e-4, -5e-4, 1e-3, -1e-3)  # m, along the motion


def screw_path(planner, pose: sapien.Pose) -> np.ndarray | None:
    """A screw path to `pose`, or to a target nudged by up to 1 mm along the motion.

    mplib 0.1.1's screw planner fails deterministically on some exact distances (measured:
    a 13.547 cm push fails where 13.54 and 13.56 cm succeed), so repeating the same call
    does not help; a sub-millimetre nudge does, and is itself deterministic.
    """
    tcp = planner.env.agent.tcp.pose.sp.p
    delta = np.asarray(pose.p, float) - tcp
    unit = delta / np.linalg.norm(delta) if np.linalg.norm(delta) > 1e-6 else np.array([0.0, 0.0, 1.0])
    for nudge in NUDGES:
        path = planner.screw(sapien.Pose(p=np.asarray(pose.p, float) + nudge * unit, q=pose.q))
        if path is not None:
            return path
    return None


def screw_to(planner, pose: sapien.Pose, gripper: float, what: str, settle: int = 3) -> np.ndarray:
    """Actions of a straight-line (screw) TCP motion to `pose`; OracleFailure naming `what` if none."""
    path = screw_path(planner, pose)
    if path is None:
        raise OracleFailure(f"no screw path for phase {what!r}")
    return path_actions(path, gripper, settle=settle)


def move_to(planner, pose: sapien.Pose, gripper: float, what: str) -> np.ndarray:
    """Actions of a screw motion to `pose`, or an RRT-Connect path where no screw exists."""
    path = screw_path(planner, pose)
    if path is None:
        path = planner.rrt(pose)
    if path is None:
        raise OracleFailure(f"no path for phase {what!r}")
    return path_actions(path, gripper)


def descend_onto(env, planner, target: sapien.Pose, gripper: float, clearance: float,
                 what: str) -> Iterator[np.ndarray]:
    """Go to `clearance` above `target` (lifting first if the TCP is lower), then straight down."""
    tcp = env.agent.tcp.pose.sp
    high = max(float(target.p[2]) + clearance, float(tcp.p[2]))
    if tcp.p[2] < high - 0.02:
        yield screw_to(planner, sapien.Pose(p=[*tcp.p[:2], high], q=tcp.q), gripper, f"{what}: lift")
    yield move_to(planner, sapien.Pose(p=[*target.p[:2], high], q=target.q), gripper, f"{what}: above")
    yield screw_to(planner, target, gripper, f"{what}: down")


def slide_along(env, planner, direction: np.ndarray, distance: float, gripper: float,
                what: str, hold: int = 3) -> np.ndarray:
    """Actions moving the TCP straight by `distance` along world `direction`, orientation kept.

    The last target is held for `hold` steps, so a spring-loaded joint pushed against it
    stays pushed (the controller keeps pressing towards the commanded pose).
    """
    tcp = env.agent.tcp.pose.sp
    unit = np.asarray(direction, float) / np.linalg.norm(direction)
    return screw_to(planner, sapien.Pose(p=tcp.p + distance * unit, q=tcp.q), gripper, what, settle=hold)


def push_drawer_closed(env, planner, standoff: float = 0.05, leave_open: float = 0.01,
                       clearance: float = 0.10, back_off: float = 0.05, pitch_deg: float = 45.0,
                       hold: int = 10) -> Iterator[np.ndarray]:
    """Push the env's task drawer (`env.drawer_joint` / `env.drawer_link`) in to its stop.

    Args:
        env: an env with the `DrawerCabinetMixin` cabinet.
        planner: the `PandaPlanner`.
        standoff: TCP distance in front of the handle bar's centre before the push.
        leave_open: opening at which the handle bar's centre would sit at the final TCP.
            The pitched fingertips meet the bar ahead of the TCP, so the drawer reaches its
            stop (measured: 0.0 cm open on bank entries 0-59 of both banks, against 3.3 cm
            with the hand pointing straight down, when its camera met the cabinet front).
        clearance: height above the handle from which the fingers come down.
        back_off: how far the TCP withdraws along the axis after the push.
        pitch_deg: forward tilt of the hand (`fingertips_lead`); 40-50 degrees all close
            the drawer on entries 0-19.
        hold: steps the push's end is held, so the drawer is at rest against its stop
            before the hand withdraws (the strict criterion asks for it at rest).
    """
    joint, link = env.drawer_joint, env.drawer_link
    push = -joint_axis(joint)
    push[2] = 0.0
    push /= np.linalg.norm(push)
    handle = link_point(link, env.cabinet_spec.extra["handle_centers"][link.name])
    # Either half turn of the camera side: the camera-away one is often beyond joint 7's range.
    q = fingertips_lead(top_down_q(-push, near=env.agent.tcp.pose.sp.q), push, pitch_deg)
    start = sapien.Pose(p=handle - standoff * push, q=q)
    yield from descend_onto(env, planner, start, GRIPPER_CLOSED, clearance, "to the handle")
    travel = standoff + joint_position(env.cabinet, joint) - leave_open
    yield slide_along(env, planner, push, travel, GRIPPER_CLOSED, "push along the drawer axis", hold=hold)
    yield slide_along(env, planner, -push, back_off, GRIPPER_CLOSED, "back off")
