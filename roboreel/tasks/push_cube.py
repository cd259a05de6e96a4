"""push_cube: push the cube away from where it started.

**Task description:** the Panda pushes the blue cube lying on the table along the table
top, without having to grasp it. Language: "Push the cube away from its original
position."

**Randomizations:**
- the cube's xy centre is uniform in a square of half-side `spawn_half_extent` (10 cm)
  around the table centre; it lies flat, with a uniform random yaw;
- the robot's rest pose gets Gaussian joint noise (`robot_init_qpos_noise`);
- with `distract=True`, 1-2 distractors (see `roboreel.tasks.distractors`).

**Success conditions:**
- the cube's centre has travelled at least `push_distance` (5 cm) in the xy-plane, in any
  direction, from its start. The start is the cube's xy when the episode begins: taken at
  the first `evaluate()` after each `reset` (ManiSkill's reset ends with one), so a state
  restored from a bank (`reset_to_env_states`, which skips `_initialize_task`) starts
  from the restored cube, exactly like a freshly seeded episode.

**Progress reported:** `displacement` (xy distance of the cube's centre from its start, m).
"""

from __future__ import annotations

import numpy as np
import sapien
import torch

from roboreel.tasks.base import RoboReelEnv, register_task


def _default_cube(scene, name, **kw):
    from roboreel.assets.primitives import build_cube

    return build_cube(scene, name, **kw)


@register_task("push_cube", "RoboReel-PushCube-v1", max_episode_steps=270, version=1)
class PushCubeEnv(RoboReelEnv):
    """Push the blue cube at least 5 cm away from its start in the xy-plane."""

    def __init__(self, *args, push_distance=0.05, cube_half_size=0.025, spawn_half_extent=0.1, **kwargs):
        self.push_distance = push_distance
        self.cube_half_size = cube_half_size
        self.spawn_half_extent = spawn_half_extent
        self.start_xy: torch.Tensor | None = None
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

    def reset(self, *args, **kwargs):
        # Forget the old start: the evaluate() that ends reset (after the state is set,
        # by _initialize_task or by reset_to_env_states) records the new one.
        self.start_xy = None
        return super().reset(*args, **kwargs)

    def evaluate(self) -> dict:
        xy = self.cube.pose.p[:, :2]
        if self.start_xy is None:
            self.start_xy = xy.clone()
        displacement = torch.linalg.norm(xy - self.start_xy, dim=1)
        return dict(success=displacement >= self.push_distance, displacement=displacement)
