"""empty_basket: take the panda toy and the elephant toy out of the basket, in any order.

**Task description:** a round basket on the table holds the panda and the elephant soft
toys. The Panda takes each toy out and puts it on the table. Language: "Remove the two
toys from the basket in any order."

**Randomizations:**
- the basket's xy is uniform in the rectangle `spawn_x` x `spawn_y` (in front of the
  robot; basket and toys wholly in the front camera's view: the arm at rest hides the
  table behind x = -0.12 near y = 0), with a uniform random yaw;
- the two toys lie on the basket's floor on opposite sides of its centre, along a uniform
  random direction: each toy's centre is between `toy_gap` / 2 beyond its footprint radius
  from the centre (so the two never touch) and `wall_margin` short of the inner wall; each
  faces a uniform random way. They start `drop` (3 mm) above the floor and settle within
  the bank builder's 10 settling steps;
- the robot's rest pose gets Gaussian joint noise (`robot_init_qpos_noise`);
- with `distract=True`, 1-2 distractors (see `roboreel.tasks.distractors`), at least
  25 cm from the basket's centre (the toys lie within 6 cm of it, so at least 19 cm from
  each toy).

**Success conditions:** for each toy,
- its xy (origin) is more than the basket's inner rim radius plus `xy_margin` (0) from the
  basket's centre, and
- it rests: it moves slower than `rest_speed` (5 cm/s);
and, with `require_release` (on by default), the gripper holds neither toy; and the basket
stays where it was: upright within `basket_max_tilt_deg` (20 degrees) and within
`basket_max_shift` (10 cm) in xy of its position at reset (snapshot when `reset` returns,
so also after a bank restore). Measured: when "out" also counted a toy anywhere above the
rim, the random policy scored 100% in its first WD run by flinging both toys into the air
for a frame; with the rest condition but no basket condition still 60-65%, by knocking
the basket over or off the table.

**Strict (`task.criterion=strict`):** each toy at rest (also under 0.5 rad/s), the basket
upright within 10 degrees and within 5 cm of where it started (tighter than the 20 degrees
and 10 cm above), and the arm no longer moving fast (every joint under `criteria.ARM_REST_SPEED`, 0.3 rad/s).

**Progress reported:** `panda_toy_out`, `elephant_toy_out` (each toy outside the rim,
resting or not), `toys_out` (how many of those, 0-2), `toys_resting` (how many rest),
`held` (the gripper holds a toy), `basket_in_place` (upright and not moved away).
"""

from __future__ import annotations

import numpy as np
import sapien
import torch

from roboreel.tasks import criteria
from roboreel.tasks.base import RoboReelEnv, register_task, xy
from roboreel.tasks.stack_cups import yaw_quat
from roboreel.tasks.toys_in_basket import held_any, load_basket_and_toys


@register_task("empty_basket", "RoboReel-EmptyBasket-v1", max_episode_steps=1000, version=1)
class EmptyBasketEnv(RoboReelEnv):
    """Both toys out of the basket."""

    def __init__(self, *args, xy_margin=0.0, rest_speed=0.05, require_release=True, basket_max_tilt_deg=20.0,
                 basket_max_shift=0.10, spawn_x=(-0.05, 0.08), spawn_y=(-0.12, 0.12), toy_gap=0.006,
                 wall_margin=0.004, drop=0.003, **kwargs):
        self.xy_margin, self.rest_speed, self.require_release = xy_margin, rest_speed, require_release
        self.basket_max_tilt_deg, self.basket_max_shift = basket_max_tilt_deg, basket_max_shift
        self.spawn_x, self.spawn_y = tuple(spawn_x), tuple(spawn_y)
        self.toy_gap, self.wall_margin, self.drop = toy_gap, wall_margin, drop
        super().__init__(*args, **kwargs)

    def _load_task_objects(self, options: dict) -> None:
        load_basket_and_toys(self)

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        rng = self._episode_rng
        spec = self.basket_obj.spec
        c = np.array([rng.uniform(*self.spawn_x), rng.uniform(*self.spawn_y)])
        self.basket.set_pose(sapien.Pose(p=[c[0], c[1], spec.rest_z], q=yaw_quat(rng.uniform(-np.pi, np.pi))))
        theta = rng.uniform(-np.pi, np.pi)
        u = np.array([np.cos(theta), np.sin(theta)])
        floor_z = spec.extra["floor_height"] + self.drop
        for side, toy in zip((1.0, -1.0), self.toys.values(), strict=True):
            r = toy.spec.footprint_radius
            near = r + self.toy_gap / 2
            far = spec.extra["inner_bottom_radius"] - self.wall_margin - r
            if far < near:
                raise ValueError(f"{toy.spec.name} does not fit beside the other toy in the basket")
            p = c + side * rng.uniform(near, far) * u
            q = yaw_quat(rng.uniform(-np.pi, np.pi))
            toy.entity.set_pose(sapien.Pose(p=[p[0], p[1], floor_z + toy.spec.rest_z], q=q))

    def _task_footprints(self) -> list:
        # The toys lie inside the basket: the basket's disc covers all three objects.
        return [(xy(self.basket), self.basket_obj.spec.footprint_radius)]

    def basket_in_place(self) -> torch.Tensor:
        """Upright within the tilt limit and not shifted beyond the limit since reset (batched)."""
        upright = criteria.upright(self.basket, self.basket_max_tilt_deg)
        # The start is snapshot when reset returns (also after `reset_to_env_states`).
        return upright & (self.shift("basket") <= self.basket_max_shift)

    def evaluate(self) -> dict:
        out = {k: self._outside_rim(t) for k, t in self.toys.items()}
        resting = {k: torch.linalg.norm(t.entity.linear_velocity, dim=1) <= self.rest_speed
                   for k, t in self.toys.items()}
        held = held_any(self, [t.entity for t in self.toys.values()])
        success = out["panda_toy"] & out["elephant_toy"] & resting["panda_toy"] & resting["elephant_toy"]
        if self.require_release:
            success = success & ~held
        in_place = self.basket_in_place()
        count = out["panda_toy"].int() + out["elephant_toy"].int()
        rest_count = resting["panda_toy"].int() + resting["elephant_toy"].int()
        return dict(success=success & in_place, panda_toy_out=out["panda_toy"], elephant_toy_out=out["elephant_toy"],
                    toys_out=count, toys_resting=rest_count, held=held, basket_in_place=in_place)

    def _outside_rim(self, toy) -> torch.Tensor:
        centre, p = self.basket.pose.p[:, :2], toy.entity.pose.p[:, :2]
        return torch.linalg.norm(p - centre, dim=1) > self.basket_obj.spec.extra["inner_radius"] + self.xy_margin

    def strict_conditions(self, info: dict):
        toys = [t.entity for t in self.toys.values()]
        return (criteria.at_rest(toys[0]) & criteria.at_rest(toys[1]) & criteria.upright(self.basket)
                & (self.shift("basket") <= criteria.IN_PLACE_SHIFT))
