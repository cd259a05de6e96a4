"""Phase templates shared by the solvers: the paper's five-phase pick-and-place.

pre-grasp -> grasp (close) -> transport -> pre-place -> drop. Each phase is one yielded
chunk, planned when the generator resumes, i.e. from the live state.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import sapien

from roboreel.oracles.base import OracleFailure
from roboreel.oracles.grasps import Grasp, rank_grasps
from roboreel.oracles.planner import GRIPPER_CLOSED, GRIPPER_OPEN, hold_actions, path_actions


def choose_grasp(env, planner, candidates: list[Grasp]) -> Grasp:
    """The cheapest reachable grasp by the paper's ranking cost."""
    tcp_q = env.agent.tcp.pose.sp.q
    ranked = rank_grasps(candidates, tcp_q, planner)
    if not ranked:
        raise OracleFailure("no reachable grasp candidate")
    return ranked[0][1]


def move(planner, pose: sapien.Pose, gripper: float, what: str, screw_only: bool = False) -> np.ndarray:
    """Actions moving the TCP to `pose`; raises OracleFailure naming the phase if unplannable."""
    path = planner.screw(pose) if screw_only else planner.move(pose)
    if path is None:
        raise OracleFailure(f"no path for phase {what!r}")
    return path_actions(path, gripper)


def pick(env, planner, grasp: Grasp, standoff: float = 0.06, close_steps: int = 12) -> Iterator[np.ndarray]:
    """Pre-grasp above/behind the object, approach along the grasp axis, close the gripper."""
    pre = sapien.Pose(p=grasp.pose.p - standoff * grasp.approach, q=grasp.pose.q)
    yield move(planner, pre, GRIPPER_OPEN, "pre-grasp")
    yield move(planner, grasp.pose, GRIPPER_OPEN, "grasp", screw_only=True)
    yield hold_actions(planner.qpos(), GRIPPER_CLOSED, close_steps)


def lift(env, planner, height: float, gripper: float = GRIPPER_CLOSED) -> Iterator[np.ndarray]:
    """Raise the TCP straight up by `height` keeping its orientation."""
    tcp = env.agent.tcp.pose.sp
    yield move(planner, sapien.Pose(p=tcp.p + [0, 0, height], q=tcp.q), gripper, "lift", screw_only=True)


def place(env, planner, target_p, pre_height: float = 0.08, release_steps: int = 8) -> Iterator[np.ndarray]:
    """Transport the held object above `target_p` (TCP position), lower to it, open, retreat."""
    q = env.agent.tcp.pose.sp.q
    above = sapien.Pose(p=np.asarray(target_p) + [0, 0, pre_height], q=q)
    yield move(planner, above, GRIPPER_CLOSED, "transport")
    yield move(planner, sapien.Pose(p=np.asarray(target_p), q=q), GRIPPER_CLOSED, "pre-place", screw_only=True)
    yield hold_actions(planner.qpos(), GRIPPER_OPEN, release_steps)
    tcp = env.agent.tcp.pose.sp
    yield move(planner, sapien.Pose(p=tcp.p + [0, 0, pre_height], q=tcp.q), GRIPPER_OPEN, "retreat", screw_only=True)
