"""Oracle for push_cube: scripted contact with a closed gripper, then a straight screw push.

The push runs along one of the cube's horizontal face normals, so a finger's flat outer
face meets a flat cube face. Of the four, the solver takes the one whose contact and end
points sit best inside the Panda's comfortable reach and have IK solutions. The phases read
the cube only through its pose and size (`push`), so a policy that sees the cube in its
observations runs the same motion (`baselines.video_watcher`).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import sapien
from transforms3d.quaternions import quat2mat

from roboreel.oracles.base import SOLVERS, OracleFailure
from roboreel.oracles.grasps import DOWN, grasp_pose
from roboreel.oracles.planner import GRIPPER_CLOSED
from roboreel.oracles.templates import move
from roboreel.tasks.base import ROBOT_BASE

COMFORT_REACH = 0.55  # m from the robot base in xy: the middle of the Panda's easy workspace
FINGER_HALF_THICKNESS = 0.02  # closed Panda fingers: TCP axis to the outer face of a finger, m


def _face_normals(q) -> list[np.ndarray]:
    """The cube's four horizontal face normals as unit xy vectors, for orientation q."""
    rot = quat2mat(q)
    up = int(np.argmax(np.abs(rot[2])))
    out = []
    for i in (k for k in range(3) if k != up):
        n = rot[:2, i] / np.linalg.norm(rot[:2, i])
        out += [n, -n]
    return out


def _pusher_pose(planner, xy, z: float, direction: np.ndarray) -> sapien.Pose | None:
    """A top-down TCP pose at (xy, z) whose closing axis is the push direction, or None.

    A parallel gripper is the same pusher turned by 180 degrees, so both twins are tried
    and the one whose IK is nearest the current joints is kept.
    """
    best, best_cost = None, np.inf
    q_now = planner.qpos()[:7]
    for sign in (1.0, -1.0):
        pose = grasp_pose(DOWN, sign * direction, np.array([xy[0], xy[1], z]))
        sol = planner.ik(pose)
        if sol is not None and np.abs(sol - q_now).sum() < best_cost:
            best, best_cost = pose, float(np.abs(sol - q_now).sum())
    return best


def _plan_push(planner, cube: sapien.Pose, half: float, push_by: float, gap: float, height: float):
    """(contact pose, end pose) of the best-placed feasible push, or raise OracleFailure."""
    c = np.asarray(cube.p[:2], float)
    base = np.asarray(ROBOT_BASE[:2])

    def cost(d):
        pre, end = c - d * (half + FINGER_HALF_THICKNESS + gap), c + d * push_by
        return sum(abs(np.linalg.norm(p - base) - COMFORT_REACH) for p in (pre, end))

    for d in sorted(_face_normals(cube.q), key=cost):
        pre_xy = c - d * (half + FINGER_HALF_THICKNESS + gap)
        contact = _pusher_pose(planner, pre_xy, height, np.r_[d, 0.0])
        if contact is None:
            continue
        end = sapien.Pose(p=contact.p + np.r_[d * (gap + push_by), 0.0], q=contact.q)
        if planner.ik(end) is not None:
            return contact, end
    raise OracleFailure("no reachable push direction")


def push(planner, cube: sapien.Pose, half: float, push_by: float = 0.08, gap: float = 0.02,
         height: float = 0.02, hover: float = 0.08) -> Iterator[np.ndarray]:
    """Close the gripper above the contact point, lower it beside the cube, push straight.

    Args:
        planner: a `PandaPlanner` (or an `ObservedPlanner`: only its joints and IK are read).
        cube: the cube's pose now; half: its half side (m).
        push_by: how far the cube's centre should travel (m), above the 5 cm of success.
        gap: free space between the finger and the cube before contact (m).
        height: TCP height above the table while pushing (fingertips just above it).
        hover: height above `height` from which the gripper descends (m).
    """
    contact, end = _plan_push(planner, cube, half, push_by, gap, height)
    above = sapien.Pose(p=contact.p + [0.0, 0.0, hover], q=contact.q)
    yield move(planner, above, GRIPPER_CLOSED, "pre-contact")
    yield move(planner, contact, GRIPPER_CLOSED, "contact", screw_only=True)
    yield move(planner, end, GRIPPER_CLOSED, "push", screw_only=True)


@SOLVERS.register("push_cube")
def solve(env, planner, **kwargs):
    """`push` of the env's cube, planned from the live state (keyword arguments: `push`'s)."""
    yield from push(planner, env.cube.pose.sp, env.cube_spec.half_size[0], **kwargs)
