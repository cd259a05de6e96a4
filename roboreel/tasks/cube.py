"""The cube on the table shared by pick_cube and push_cube (one scene, two goals).

Both tasks start from the same scenes (the same seeds give the same cube, table and robot
states), so either task's success (under the run's criterion) can judge a rollout of the other: a policy
shown the push video in the pick scene is judged by push's criterion too
(`judge`, the record's `shown_task_success`). The env therefore holds both tasks'
thresholds; each task's YAML names its own, the other's are the defaults here.
"""

from __future__ import annotations

import numpy as np
import sapien
import torch

from roboreel.tasks import criteria
from roboreel.tasks.base import RoboReelEnv


def _default_cube(scene, name, **kw):
    from roboreel.assets.primitives import build_cube

    return build_cube(scene, name, **kw)


class CubeOnTableEnv(RoboReelEnv):
    """A blue cube lying flat at a random xy (square of half-side `spawn_half_extent`) and yaw.

    Args:
        cube_half_size: half the cube's edge (m).
        spawn_half_extent: half-side of the square its centre is drawn in (m).
        lift_height: pick_cube: the cube's bottom at least this far above the table (m).
        require_grasp: pick_cube: ... and held by the gripper.
        push_distance: push_cube: the cube's centre moved at least this far in xy (m).
        max_push: push_cube strict: ... and at most this far (m).
    """

    JUDGED_TASKS = ("pick_cube", "push_cube")

    def __init__(self, *args, cube_half_size=0.025, spawn_half_extent=0.1, lift_height=0.03, require_grasp=True,
                 push_distance=0.05, max_push=0.25, **kwargs):
        self.cube_half_size = cube_half_size
        self.spawn_half_extent = spawn_half_extent
        self.lift_height, self.require_grasp = lift_height, require_grasp
        self.push_distance, self.max_push = push_distance, max_push
        super().__init__(*args, **kwargs)

    def _load_task_objects(self, options: dict) -> None:
        built = self.build_object("cube", _default_cube, half_size=self.cube_half_size)
        self.cube, self.cube_spec = built.entity, built.spec

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        rng = self._episode_rng
        p = rng.uniform(-self.spawn_half_extent, self.spawn_half_extent, size=2)
        yaw = rng.uniform(-np.pi, np.pi)
        q = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        self.cube.set_pose(sapien.Pose(p=[p[0], p[1], self.cube_spec.rest_z], q=q))

    # ------------------------------------------------------------------ the two tasks' criteria
    def lift_reading(self) -> dict:
        """pick_cube's paper reading of the state: `lift` (m), `grasped`, and its `success`."""
        lift = self.cube.pose.p[:, 2] - self.cube_spec.half_size[2]
        grasped = self.agent.is_grasping(self.cube)
        success = lift >= self.lift_height
        if self.require_grasp:
            success = success & grasped
        return dict(success=success, lift=lift, grasped=grasped)

    def push_strict(self, displacement: torch.Tensor) -> torch.Tensor:
        """What push_cube's strict reading adds to its paper success, given the cube's xy displacement:
        moved at most `max_push`, at rest, on a face, on the table top, not in the gripper."""
        on_table = (self.cube.pose.p[:, 2] - self.cube_spec.rest_z).abs() <= 0.005
        return ((displacement <= self.max_push) & criteria.at_rest(self.cube)
                & criteria.face_down(self.cube) & on_table & ~self.agent.is_grasping(self.cube))

    def judge(self, task: str, info: dict) -> torch.Tensor:
        """Either cube task's success on the current state under this env's criterion, batched, whichever
        task this env is.

        Computed from the state (the cube's pose, velocities and grasp; its xy displacement since
        the episode started), so a task's own judgement is its `success`; `info` is the current
        state's (its `arm_speed` is read under strict).
        """
        if task == "pick_cube":
            paper, strict = self.lift_reading()["success"], None
        elif task == "push_cube":
            displacement = self.shift("cube")
            paper, strict = displacement >= self.push_distance, self.push_strict(displacement)
        else:
            return super().judge(task, info)
        if self.criterion != "strict":
            return paper
        at_rest = info["arm_speed"] <= self.arm_rest_speed
        return paper & at_rest if strict is None else paper & strict & at_rest
