"""The 36-d proprioceptive state, assembled in one place.

ManiSkill's `state` observation is not a fixed-size vector, so the paper's 36-d robot
state is built explicitly. Layout (indices into the vector):

| slice   | size | what                                                          |
|---------|------|---------------------------------------------------------------|
| 0:9     | 9    | joint positions: 7 arm joints, 2 finger joints (rad, m)       |
| 9:18    | 9    | joint velocities, same order                                  |
| 18:26   | 8    | the previous action (7 arm joint targets + gripper target)    |
| 26:29   | 3    | TCP position in the world frame (m)                           |
| 29:33   | 4    | TCP orientation, quaternion wxyz                              |
| 33:36   | 3    | TCP linear velocity in the world frame (m/s)                  |

The previous action is the all-open rest target before the first step.
"""

from __future__ import annotations

import numpy as np

PROPRIO_DIM = 36
PROPRIO_LAYOUT: dict[str, slice] = {
    "qpos": slice(0, 9),
    "qvel": slice(9, 18),
    "prev_action": slice(18, 26),
    "tcp_pos": slice(26, 29),
    "tcp_quat": slice(29, 33),
    "tcp_lin_vel": slice(33, 36),
}
# Finer names for parts of `qpos`, for a policy that reads some of the joints and not others
# (the fingers' opening says whether a grasp closed; the arm joints trace which trajectory it is).
PROPRIO_VIEWS: dict[str, slice] = {
    "arm_qpos": slice(0, 7),
    "finger_qpos": slice(7, 9),
}


def proprio_state(agent, prev_action: np.ndarray) -> np.ndarray:
    """Assemble the 36-d state of a (single-env) ManiSkill Panda agent."""
    robot = agent.robot
    out = np.empty(PROPRIO_DIM, dtype=np.float32)
    out[PROPRIO_LAYOUT["qpos"]] = robot.get_qpos()[0].numpy()
    out[PROPRIO_LAYOUT["qvel"]] = robot.get_qvel()[0].numpy()
    out[PROPRIO_LAYOUT["prev_action"]] = prev_action
    raw = agent.tcp.pose.raw_pose[0].numpy()
    out[PROPRIO_LAYOUT["tcp_pos"]] = raw[:3]
    out[PROPRIO_LAYOUT["tcp_quat"]] = raw[3:7]
    out[PROPRIO_LAYOUT["tcp_lin_vel"]] = agent.tcp.linear_velocity[0].numpy()
    return out
