"""stack_cups: nest the red cup in the dark-blue cup, then the light-blue cup in the red one.

**Task description:** three tapered plastic cups (red, dark blue, light blue) stand upright
on the table. The Panda puts the red cup on the dark-blue cup, then the light-blue cup on
top. Language: "Stack the red cup on the dark blue cup, then stack the light blue cup on
top."

The procedural cups (`roboreel.assets.meshes.build_cup`) are identical tapered cups, so a
cup put on another *nests*: it slides in until its base rests on the lower cup's inner wall,
its origin `spec.extra["nest_height"]` (4 cm with the default sizes, plus a few mm from the
polygonal collision) above the lower cup's origin. A "stack" here is therefore a nest, the
way the paper's real cups stack.

**Randomizations:**
- each cup's xy is uniform in the rectangle `spawn_x` x `spawn_y` (in front of the robot;
  the front camera sees the whole rectangle, while the arm at rest hides the table behind
  x = -0.12 near y = 0), drawn by rejection sampling so that any two cups' footprint discs
  stay `spawn_gap` (4 cm: room for the open fingers) apart; each stands upright with a
  uniform random yaw;
- the robot's rest pose gets Gaussian joint noise (`robot_init_qpos_noise`);
- with `distract=True`, 1-2 distractors (see `roboreel.tasks.distractors`).

**Success conditions:**
- the red and the light-blue cups' xy are each within `xy_tolerance` (1.5 cm) of the
  dark-blue cup's xy;
- the z order is dark blue < red < light blue, each cup's origin between `min_gap` (2 cm)
  and `max_gap` (6 cm) above the one below it: a nested cup sits about 4.4 cm up, a cup
  resting tilted on a rim, or beside the stack, is outside that window;
- and no cup is held by the gripper (`require_release`, on by default): the paper judges
  final positions, and a cup held in place is not yet stacked.

**Strict (`task.criterion=strict`):** every cup at rest (under 5 cm/s and 0.5 rad/s), the
bottom (dark-blue) cup upright within 10 degrees, and the arm no longer moving fast (every joint under `criteria.ARM_REST_SPEED`, 0.3 rad/s).

**Progress reported:** `red_on_dark_blue`, `light_blue_on_red` (each pair nested as above),
`xy_error` (largest xy distance of the upper cups from the dark-blue cup, m), `held` (the
gripper holds a cup).
"""

from __future__ import annotations

import numpy as np
import sapien
import torch

from roboreel.tasks import criteria
from roboreel.tasks.base import RoboReelEnv, register_task

CUPS = ("dark_blue_cup", "red_cup", "light_blue_cup")  # bottom to top


def _default_cup(color):
    def build(scene, name, **kw):
        from roboreel.assets.meshes import build_cup

        return build_cup(scene, name, color=color, **kw)

    return build


def sample_separated_xy(rng, radii, regions, gap, max_tries=1000) -> list[np.ndarray]:
    """Rejection-sample one xy per footprint radius so that every two discs stay `gap` apart.

    Args:
        rng: the episode's numpy RandomState.
        radii: footprint radius of each object.
        regions: per object, ((x0, x1), (y0, y1)): the rectangle its centre is drawn from.
        gap: free space required between any two footprint discs.
        max_tries: whole-layout attempts before giving up.
    """
    for _ in range(max_tries):
        out = []
        for r, (xr, yr) in zip(radii, regions, strict=True):
            p = np.array([rng.uniform(*xr), rng.uniform(*yr)])
            if any(np.linalg.norm(p - q) < r + rq + gap for q, rq in zip(out, radii, strict=False)):
                break
            out.append(p)
        else:
            return out
    raise RuntimeError(f"no collision-free layout for radii {list(radii)} in {max_tries} tries")


def yaw_quat(yaw: float) -> list[float]:
    """wxyz quaternion of a rotation by `yaw` about world z."""
    return [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]


@register_task("stack_cups", "RoboReel-StackCups-v1", max_episode_steps=1030, version=1)
class StackCupsEnv(RoboReelEnv):
    """Nest red in dark blue, then light blue in red."""

    def __init__(self, *args, xy_tolerance=0.015, min_gap=0.02, max_gap=0.06, require_release=True,
                 spawn_x=(-0.08, 0.12), spawn_y=(-0.22, 0.22), spawn_gap=0.04, **kwargs):
        self.xy_tolerance, self.min_gap, self.max_gap = xy_tolerance, min_gap, max_gap
        self.require_release = require_release
        self.spawn_x, self.spawn_y, self.spawn_gap = tuple(spawn_x), tuple(spawn_y), spawn_gap
        super().__init__(*args, **kwargs)

    def _load_task_objects(self, options: dict) -> None:
        self.cups = {}
        for key in CUPS:
            self.cups[key] = self.build_object(key, _default_cup(key.removesuffix("_cup")))
        self.dark_blue_cup, self.red_cup, self.light_blue_cup = (self.cups[k].entity for k in CUPS)

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        rng = self._episode_rng
        built = [self.cups[k] for k in CUPS]
        region = (self.spawn_x, self.spawn_y)
        spots = sample_separated_xy(rng, [b.spec.footprint_radius for b in built],
                                    [region] * len(built), self.spawn_gap)
        for b, p in zip(built, spots, strict=True):
            q = yaw_quat(rng.uniform(-np.pi, np.pi))
            b.entity.set_pose(sapien.Pose(p=[p[0], p[1], b.spec.rest_z], q=q))

    def _xy_error(self, lower, upper) -> torch.Tensor:
        return torch.linalg.norm(upper.pose.p[:, :2] - lower.pose.p[:, :2], dim=1)

    def _nested(self, lower, upper) -> torch.Tensor:
        """Whether `upper` sits on `lower`: xy within tolerance, origin z gap in the window."""
        dz = upper.pose.p[:, 2] - lower.pose.p[:, 2]
        aligned = self._xy_error(lower, upper) <= self.xy_tolerance
        return aligned & (dz >= self.min_gap) & (dz <= self.max_gap)

    def evaluate(self) -> dict:
        base, red, light = self.dark_blue_cup, self.red_cup, self.light_blue_cup
        red_ok = self._nested(base, red)
        # "same xy for all three": the top cup is also measured against the bottom one
        light_ok = self._nested(red, light) & (self._xy_error(base, light) <= self.xy_tolerance)
        held = self.agent.is_grasping(base) | self.agent.is_grasping(red) | self.agent.is_grasping(light)
        success = red_ok & light_ok
        if self.require_release:
            success = success & ~held
        xy_error = torch.maximum(self._xy_error(base, red), self._xy_error(base, light))
        return dict(success=success, red_on_dark_blue=red_ok, light_blue_on_red=light_ok,
                    xy_error=xy_error, held=held)

    def strict_conditions(self, info: dict):
        cups = (self.dark_blue_cup, self.red_cup, self.light_blue_cup)
        resting = criteria.at_rest(cups[0]) & criteria.at_rest(cups[1]) & criteria.at_rest(cups[2])
        return resting & criteria.upright(self.dark_blue_cup)
