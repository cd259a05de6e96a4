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

**Strict (`task.criterion=strict`):** the paper's conditions with the arm no longer moving
fast (every joint under `criteria.ARM_REST_SPEED`, 0.3 rad/s): a cube carried past 3 cm on
the way up, or swung while grasped, is not yet lifted. The cube itself is not asked to be
still: held by the oracle's resting arm it still creeps in the fingers (measured 2-3 cm/s
and about 1 rad/s on bank entries 0-2).

**Progress reported:** `lift` (height of the cube's bottom above the table, m),
`grasped` (the gripper holds the cube).
"""

from __future__ import annotations

from roboreel.tasks.base import register_task
from roboreel.tasks.cube import CubeOnTableEnv


@register_task("pick_cube", "RoboReel-PickCube-v1", max_episode_steps=280, version=1)
class PickCubeEnv(CubeOnTableEnv):
    """Lift the blue cube at least 3 cm above the table (its thresholds: `CubeOnTableEnv`'s)."""

    def evaluate(self) -> dict:
        return self.lift_reading()
