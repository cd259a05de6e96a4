"""pick_cube: lift the cube above the table.

**Task description:** the Panda grasps the blue cube lying on the table and lifts it.
Language: "Lift the cube above the table."

**Randomizations:**
- the cube's xy centre is uniform in a square of half-side `spawn_half_extent` (10 cm)
  around the table centre; it lies flat, with a uniform random yaw;
- the robot's rest pose gets Gaussian joint noise (`robot_init_qpos_noise`);
- with `distract=True`, 1-2 distractors (see `roboreel.tasks.distractors`).

**Success conditions:**
- the cube's bottom face is at least `lift_height` (3 cm) above the table top,
- and the gripper holds it (`require_grasp`, on by default). The paper states only the
  height; without the grasp a random policy that flicks the cube into the air "succeeds"
  for one frame (measured: 5% of random rollouts on the bank), which no reader would call
  lifting.

**Progress reported:** `lift` (height of the cube's bottom above the table, m),
`grasped` (the gripper holds the cube).
"""

from __future__ import annotations

import numpy as np
import sapien
import torch

from roboreel.tasks.base import RoboReelEnv, register_task


def _default_cube(scene, name, **kw):
    from roboreel.assets.primitives import build_cube

    return build_cube(scene, name, **kw)


@register_task("pick_cube", "RoboReel-PickCube-v1", max_episode_steps=280, version=1)
class PickCubeEnv(RoboReelEnv):
    """Lift the blue cube at least 3 cm above the table."""

    def __init__(self, *args, lift_height=0.03, require_grasp=True, cube_half_size=0.025,
                 spawn_half_extent=0.1, **kwargs):
        self.lift_height, self.require_grasp = lift_height, require_grasp
        self.cube_half_size = cube_half_size
        self.spawn_half_extent = spawn_half_extent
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

    def evaluate(self) -> dict:
        lift = self.cube.pose.p[:, 2] - self.cube_spec.half_size[2]
        grasped = self.agent.is_grasping(self.cube)
        success = lift >= self.lift_height
        if self.require_grasp:
            success = success & grasped
        return dict(success=success, lift=lift, grasped=grasped)
