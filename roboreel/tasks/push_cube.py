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

**Strict (`task.criterion=strict`):** the cube has moved 5 cm to `max_push` (25 cm) and
rests upright on the table: under 5 cm/s and 0.5 rad/s, a face within 10 degrees of flat,
its bottom within 5 mm of the table top, not in the gripper; and the arm no longer moving fast (every joint under `criteria.ARM_REST_SPEED`, 0.3 rad/s).
Measured: the random policy "pushes" 38 % of cubes by 5 cm under the paper's reading,
mostly by knocking them away or over.

**Progress reported:** `displacement` (xy distance of the cube's centre from its start, m).
"""

from __future__ import annotations

import torch

from roboreel.tasks.base import register_task
from roboreel.tasks.cube import CubeOnTableEnv


@register_task("push_cube", "RoboReel-PushCube-v1", max_episode_steps=270, version=1)
class PushCubeEnv(CubeOnTableEnv):
    """Push the blue cube at least 5 cm (`push_distance`) away from its start in the xy-plane."""

    def __init__(self, *args, **kwargs):
        # `push_distance` and `max_push` are `CubeOnTableEnv`'s: the pick scene judges a push too.
        self.start_xy: torch.Tensor | None = None
        super().__init__(*args, **kwargs)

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

    def strict_conditions(self, info: dict):
        return self.push_strict(info["displacement"])
