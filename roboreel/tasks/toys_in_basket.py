"""toys_in_basket: put the panda toy and the elephant toy in the basket, in any order.

**Task description:** the panda and the elephant soft toys and a round basket stand on the
table. The Panda picks up each toy and puts it in the basket. Language: "Pick up the two
toys and place them in the basket in any order."

**Randomizations:**
- the basket's centre is uniform in the rectangle `basket_x` x `basket_y`, each toy's in
  `toy_x` x `toy_y` (in front of the robot and wholly in the front camera's view: the arm
  at rest hides the table behind x = -0.12 near y = 0), drawn by rejection sampling so
  that the toys' footprint discs stay `spawn_gap` (4 cm) apart and each stays
  `basket_gap` (8 cm) from the basket's: the Panda's hand is 20 cm wide across its
  fingers and passes below the 9 cm rim when it grasps a toy, so a toy closer to the
  basket cannot always be picked. Each object gets a uniform random yaw (the toys stand
  upright, facing any way);
- the robot's rest pose gets Gaussian joint noise (`robot_init_qpos_noise`);
- with `distract=True`, 1-2 distractors (see `roboreel.tasks.distractors`).

**Success conditions:** for each toy (`toy_in_basket`):
- its xy (origin, the centre of its bounding box) lies within the basket's inner rim
  radius, less `xy_margin` (0), of the basket's centre;
- its origin is below the basket's rim (the basket's bottom plus its rim height), less
  `rim_margin` (0);
- and, with `require_release` (on by default), the gripper holds neither toy: the paper
  judges final positions, and a toy held inside the basket has not been put there.

**Strict (`task.criterion=strict`):** both toys at rest (under 5 cm/s and 0.5 rad/s), the
basket upright within 10 degrees and within 5 cm of where it started, and the arm no longer moving fast (every joint under `criteria.ARM_REST_SPEED`, 0.3 rad/s).

**Progress reported:** `panda_toy_in_basket`, `elephant_toy_in_basket` (each toy's test
above), `toys_in_basket` (how many, 0-2), `held` (the gripper holds a toy).
"""

from __future__ import annotations

import numpy as np
import sapien
import torch

from roboreel.tasks import criteria
from roboreel.tasks.base import RoboReelEnv, register_task
from roboreel.tasks.stack_cups import sample_separated_xy, yaw_quat

TOYS = ("panda_toy", "elephant_toy")


def default_basket(scene, name, **kw):
    """The procedural basket (`roboreel.assets.meshes.build_basket`)."""
    from roboreel.assets.meshes import build_basket

    return build_basket(scene, name, **kw)


def default_toy(kind):
    """The procedural builder of toy `kind` ("panda_toy" or "elephant_toy")."""

    def build(scene, name, **kw):
        from roboreel.assets import toys

        return getattr(toys, f"build_{kind}")(scene, name, **kw)

    return build


def toy_in_basket(toy, basket, xy_margin: float = 0.0, rim_margin: float = 0.0) -> torch.Tensor:
    """Whether toy lies in basket (BuiltAssets): xy within the inner rim, origin below the rim.

    Args:
        toy, basket: the toy's and the basket's BuiltAsset.
        xy_margin: how far inside the inner rim radius the toy's xy must be.
        rim_margin: how far below the rim the toy's origin must be.
    """
    ex = basket.spec.extra
    bp, tp = basket.entity.pose.p, toy.entity.pose.p
    inside = torch.linalg.norm(tp[:, :2] - bp[:, :2], dim=1) <= ex["inner_radius"] - xy_margin
    rim_z = bp[:, 2] - basket.spec.rest_z + ex["rim_height"]
    return inside & (tp[:, 2] <= rim_z - rim_margin)


def load_basket_and_toys(env) -> None:
    """Build the basket and the two toys of the basket tasks (this one and empty_basket)."""
    env.basket_obj = env.build_object("basket", default_basket)
    env.toys = {k: env.build_object(k, default_toy(k)) for k in TOYS}
    env.basket = env.basket_obj.entity


def held_any(env, actors) -> torch.Tensor:
    """Whether the gripper holds any of `actors`."""
    held = env.agent.is_grasping(actors[0])
    for a in actors[1:]:
        held = held | env.agent.is_grasping(a)
    return held


@register_task("toys_in_basket", "RoboReel-ToysInBasket-v1", max_episode_steps=880, version=1)
class ToysInBasketEnv(RoboReelEnv):
    """Both toys in the basket."""

    def __init__(self, *args, xy_margin=0.0, rim_margin=0.0, require_release=True,
                 basket_x=(-0.1, 0.08), basket_y=(-0.12, 0.12), toy_x=(-0.1, 0.12),
                 toy_y=(-0.22, 0.22), spawn_gap=0.04, basket_gap=0.08, **kwargs):
        self.xy_margin, self.rim_margin, self.require_release = xy_margin, rim_margin, require_release
        self.basket_region = (tuple(basket_x), tuple(basket_y))
        self.toy_region = (tuple(toy_x), tuple(toy_y))
        self.spawn_gap, self.basket_gap = spawn_gap, basket_gap
        super().__init__(*args, **kwargs)

    def _load_task_objects(self, options: dict) -> None:
        load_basket_and_toys(self)

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        rng = self._episode_rng
        built = [self.basket_obj, *self.toys.values()]
        radii = [b.spec.footprint_radius for b in built]
        radii[0] += self.basket_gap - self.spawn_gap  # so toy-basket pairs keep basket_gap
        regions = [self.basket_region] + [self.toy_region] * len(self.toys)
        spots = sample_separated_xy(rng, radii, regions, self.spawn_gap)
        for b, p in zip(built, spots, strict=True):
            q = yaw_quat(rng.uniform(-np.pi, np.pi))
            b.entity.set_pose(sapien.Pose(p=[p[0], p[1], b.spec.rest_z], q=q))

    def evaluate(self) -> dict:
        inside = {k: toy_in_basket(t, self.basket_obj, self.xy_margin, self.rim_margin)
                  for k, t in self.toys.items()}
        held = held_any(self, [t.entity for t in self.toys.values()])
        success = inside["panda_toy"] & inside["elephant_toy"]
        if self.require_release:
            success = success & ~held
        count = inside["panda_toy"].int() + inside["elephant_toy"].int()
        return dict(success=success, panda_toy_in_basket=inside["panda_toy"],
                    elephant_toy_in_basket=inside["elephant_toy"], toys_in_basket=count, held=held)

    def strict_conditions(self, info: dict):
        toys = [t.entity for t in self.toys.values()]
        return (criteria.at_rest(toys[0]) & criteria.at_rest(toys[1]) & criteria.upright(self.basket)
                & (self.shift("basket") <= criteria.IN_PLACE_SHIFT))
