"""mplib motion planning for the RoboReel Panda, planning from the live simulator state.

Screw motions first (deterministic), RRT-Connect as the fallback. mplib 0.1.1 exposes
no seed, yet its IK restarts draw from libc's `rand` (pinocchio's random
configurations) and RRT-Connect from OMPL's seed generator. Both are reset to the same
seed before every IK and RRT call (`seed_planning`), so a plan depends only on the
state it starts from: the same bank entry gives the same trajectory in any process,
first rollout or fiftieth. Measured before this: rerun, 4 (ND) and 5 (WD) of 60
push_cube rollouts took another IK branch, and a process's first solve differed from
its later ones.
"""

from __future__ import annotations

import ctypes
import logging
from functools import cache
from pathlib import Path

import mplib
import numpy as np
import sapien

GRIPPER_OPEN, GRIPPER_CLOSED = 1.0, -1.0  # normalized gripper targets of pd_joint_pos
PLANNING_SEED = 1
OMPL_LOG_NONE = 4  # ompl::msg::LOG_NONE

log = logging.getLogger(__name__)


@cache
def _native_rngs():
    """(libc, libompl) of this process, or (libc, None) when mplib's OMPL cannot be found."""
    libc = ctypes.CDLL(None)
    found = sorted((Path(mplib.__file__).parent.parent / "mplib.libs").glob("libompl-*.so*"))
    if not found:
        log.warning("mplib's bundled OMPL was not found: RRT-Connect fallbacks are unseeded, and an "
                    "oracle trajectory may differ between processes")
        return libc, None
    return libc, ctypes.CDLL(str(found[0]))  # the copy pymp already loaded: dlopen returns it


def seed_planning(seed: int = PLANNING_SEED) -> None:
    """Reset the IK restarts' and RRT-Connect's random streams (see the module docstring)."""
    libc, ompl = _native_rngs()
    libc.srand(ctypes.c_uint(seed))
    if ompl is None:
        return
    # setSeed after the first plan logs an error but does reseed the seed generator
    # (OMPL 1.6, RandomNumbers.cpp); the message is muted, the log level restored.
    level = ompl._ZN4ompl3msg11getLogLevelEv()
    ompl._ZN4ompl3msg11setLogLevelENS0_8LogLevelE(OMPL_LOG_NONE)
    ompl._ZN4ompl3RNG7setSeedEm(ctypes.c_ulong(seed))
    ompl._ZN4ompl3msg11setLogLevelENS0_8LogLevelE(level)


class PandaPlanner:
    """Plans arm joint paths for the Panda of a (single, CPU) RoboReel env.

    Args:
        env: the unwrapped RoboReel env.
        vel_scale, acc_scale: fractions of the URDF's joint velocity / acceleration limits.
    """

    def __init__(self, env, vel_scale: float = 0.9, acc_scale: float = 0.9):
        self.env = env
        robot = env.agent.robot
        self._build(env.agent.urdf_path, robot.pose.sp, env.control_timestep, vel_scale, acc_scale,
                    links=[link.get_name() for link in robot.get_links()],
                    joints=[j.get_name() for j in robot.get_active_joints()])

    def _build(self, urdf: str, base: sapien.Pose, dt: float, vel_scale: float, acc_scale: float,
               links: list[str] | None = None, joints: list[str] | None = None) -> None:
        """The mplib planner of the Panda in `urdf`, its base at `base`, paths timed at `dt`."""
        self.planner = mplib.Planner(urdf=urdf, srdf=urdf.replace(".urdf", ".srdf"), user_link_names=links or [],
                                     user_joint_names=joints or [], move_group="panda_hand_tcp")
        self.planner.set_base_pose(np.hstack([base.p, base.q]))
        self.planner.joint_vel_limits = np.asarray(self.planner.joint_vel_limits) * vel_scale
        self.planner.joint_acc_limits = np.asarray(self.planner.joint_acc_limits) * acc_scale
        self.dt = dt

    def qpos(self) -> np.ndarray:
        """The robot's current joint positions (9: arm + fingers)."""
        return self.env.agent.robot.get_qpos()[0].cpu().numpy()

    def screw(self, pose: sapien.Pose) -> np.ndarray | None:
        """A straight-line (screw) path to `pose` (world frame), or None.

        mplib 0.1.1's screw planner fails deterministically at some exact distances (13.547 cm
        fails where 13.54 and 13.56 succeed), so a failure is retried with the target nudged
        by half a millimetre and a millimetre (still deterministic).
        """
        for dz in (0.0, 0.0005, -0.0005, 0.001, -0.001):
            target = np.hstack([pose.p + [0.0, 0.0, dz], pose.q])
            res = self.planner.plan_screw(target, self.qpos(), time_step=self.dt)
            if res["status"] == "Success":
                return res["position"]
        return None

    def rrt(self, pose: sapien.Pose, planning_time: float = 1.0) -> np.ndarray | None:
        """A collision-free RRT-Connect path to `pose` (world frame), or None."""
        seed_planning()
        res = self.planner.plan_qpos_to_pose(
            np.hstack([pose.p, pose.q]), self.qpos(), time_step=self.dt,
            planning_time=planning_time, wrt_world=True,
        )
        return res["position"] if res["status"] == "Success" else None

    def move(self, pose: sapien.Pose) -> np.ndarray | None:
        """Screw motion if it exists, else RRT-Connect."""
        path = self.screw(pose)
        return path if path is not None else self.rrt(pose)

    def ik(self, pose: sapien.Pose) -> np.ndarray | None:
        """An IK solution (arm joints) for `pose` close to the current configuration, or None."""
        goal = self.planner.transform_goal_to_wrt_base(np.hstack([pose.p, pose.q]))  # IK is base-frame
        seed_planning()
        status, sols = self.planner.IK(goal, self.qpos(), n_init_qpos=20)
        if status != "Success" or not len(sols):
            return None
        q0 = self.qpos()[:7]
        return min((np.asarray(s)[:7] for s in sols), key=lambda s: np.abs(s - q0).sum())


class ObservedPlanner(PandaPlanner):
    """The same planner for a policy that sees the robot only through its observations (no env).

    The joint state is the last one given to `observe` (from the 36-d proprio); the base is
    the benchmark's fixed robot base; the URDF is the one the agent `robot_uids` loads.
    """

    def __init__(self, robot_uids: str, control_freq: int, vel_scale: float = 0.9, acc_scale: float = 0.9):
        from roboreel.tasks.base import ROBOT_BASE
        from roboreel.tasks.robot import urdf_for

        self.env, self.joints = None, np.zeros(9)
        self._build(urdf_for(robot_uids), sapien.Pose(p=list(ROBOT_BASE)), 1.0 / control_freq, vel_scale, acc_scale)

    def observe(self, qpos: np.ndarray) -> None:
        """The robot's joints now (9: arm + fingers)."""
        self.joints = np.asarray(qpos, dtype=np.float64)

    def qpos(self) -> np.ndarray:
        return self.joints


def path_actions(path: np.ndarray, gripper: float, settle: int = 3) -> np.ndarray:
    """8-d pd_joint_pos actions following a joint path, holding its end for `settle` steps."""
    arm = np.asarray(path)[:, :7]
    arm = np.vstack([arm, np.repeat(arm[-1:], settle, axis=0)])
    return np.hstack([arm, np.full((len(arm), 1), gripper)]).astype(np.float32)


def hold_actions(qpos: np.ndarray, gripper: float, steps: int) -> np.ndarray:
    """Hold the arm at `qpos` while the gripper moves to `gripper` (opening / closing)."""
    row = np.hstack([np.asarray(qpos)[:7], gripper]).astype(np.float32)
    return np.repeat(row[None], steps, axis=0)
