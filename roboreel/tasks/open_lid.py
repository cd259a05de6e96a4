"""open_lid: lift the lid off the pot and put it down on the table.

**Task description:** a pot stands on the table with its lid on; the Panda picks the lid
up by its knob and puts it down on the table beside the pot. Language: "Pick up the lid
on the pot and place it on the table."

**Randomizations:**
- the pot's xy centre is uniform in the rectangle `spawn_x` x `spawn_y` (x in [-10, 10]
  cm, y in [-15, 15] cm: in the front camera's view, not behind the resting hand, with
  free table around it for the lid), with a uniform random yaw (handles point anywhere);
- the lid sits seated on the pot (its lip inside the rim), with its own uniform yaw;
- the robot's rest pose gets Gaussian joint noise (`robot_init_qpos_noise`);
- with `distract=True`, 1-2 distractors (see `roboreel.tasks.distractors`), kept clear of
  the pot (the lid starts on it, so the two share one footprint).

**Success conditions:**
- the lid's centre is outside the pot's footprint in xy: at least the pot's radius plus
  `xy_margin` (0 cm) from the pot's axis;
- the lid's centre is between the table and the pot's top in z: at least `table_z` (0)
  and at most the pot's rim height above the pot's bottom (so a lid still held high,
  or one fallen off the table, fails);
- the lid rests: the gripper no longer holds it (`require_released`, on by default) and
  it moves slower than `rest_speed` (5 cm/s). The paper says the lid "is on the table";
  without these a lid held low beside the pot would count.

**Strict (`task.criterion=strict`):** the lid lies knob up (within 20 degrees) and at rest
(under 5 cm/s and 0.5 rad/s), the pot stands upright (within 10 degrees) within 5 cm of
where it started, and the arm no longer moving fast (every joint under `criteria.ARM_REST_SPEED`, 0.3 rad/s).

**Progress reported:** `lid_xy_dist` (xy distance lid-pot axes, m), `lid_z` (world z of
the lid's centre, m), `lid_off_pot`, `lid_low` (the two geometric conditions),
`lid_lifted` (the lid's bottom above the pot's rim: it left its seat), `lid_speed` (m/s),
`grasped` (the gripper holds the lid).
"""

from __future__ import annotations

import numpy as np
import sapien
import torch

from roboreel.tasks import criteria
from roboreel.tasks.base import RoboReelEnv, register_task, xy


def _default_pot(scene, name, **kw):
    from roboreel.assets.meshes import build_pot

    return build_pot(scene, name, **kw)


def _default_lid(scene, name, **kw):
    from roboreel.assets.meshes import build_lid

    return build_lid(scene, name, **kw)


def _yaw_pose(x: float, y: float, z: float, yaw: float) -> sapien.Pose:
    return sapien.Pose(p=[x, y, z], q=[np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


@register_task("open_lid", "RoboReel-OpenLid-v1", max_episode_steps=540, version=1)
class OpenLidEnv(RoboReelEnv):
    """Take the lid off the pot and put it on the table."""

    def __init__(self, *args, xy_margin=0.0, table_z=0.0, require_released=True, rest_speed=0.05,
                 spawn_x=(-0.1, 0.1), spawn_y=(-0.15, 0.15), **kwargs):
        self.xy_margin, self.table_z = xy_margin, table_z
        self.require_released, self.rest_speed = require_released, rest_speed
        self.spawn_x, self.spawn_y = tuple(spawn_x), tuple(spawn_y)
        super().__init__(*args, **kwargs)

    def _load_task_objects(self, options: dict) -> None:
        pot = self.build_object("pot", _default_pot)
        lid = self.build_object("lid", _default_lid)
        self.pot, self.pot_spec = pot.entity, pot.spec
        self.lid, self.lid_spec = lid.entity, lid.spec

    @property
    def pot_radius(self) -> float:
        """Radius of the pot's body (without handles): the footprint the lid must leave."""
        return float(self.pot_spec.extra.get("radius", self.pot_spec.footprint_radius))

    @property
    def pot_rim_height(self) -> float:
        """Height of the pot's rim above its bottom."""
        return float(self.pot_spec.extra.get("rim_height", 2 * self.pot_spec.half_size[2]))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        rng = self._episode_rng
        x, y = rng.uniform(*self.spawn_x), rng.uniform(*self.spawn_y)
        self.pot.set_pose(_yaw_pose(x, y, self.pot_spec.rest_z, rng.uniform(-np.pi, np.pi)))
        seat = self.lid_spec.extra.get("seat_offset", self.lid_spec.rest_z)
        self.lid.set_pose(_yaw_pose(x, y, self.pot_rim_height + seat, rng.uniform(-np.pi, np.pi)))

    def _task_footprints(self):
        # The lid starts seated on the pot: one disc covers both.
        radius = max(self.pot_spec.footprint_radius, self.lid_spec.footprint_radius)
        return [(xy(self.pot), radius)]

    def evaluate(self) -> dict:
        pot_p, lid_p = self.pot.pose.p, self.lid.pose.p
        dist = torch.linalg.norm(lid_p[:, :2] - pot_p[:, :2], dim=1)
        pot_top = pot_p[:, 2] - self.pot_spec.rest_z + self.pot_rim_height
        off = dist >= self.pot_radius + self.xy_margin
        low = (lid_p[:, 2] >= self.table_z) & (lid_p[:, 2] <= pot_top)
        lifted = lid_p[:, 2] - self.lid_spec.rest_z > pot_top
        grasped = self.agent.is_grasping(self.lid)
        speed = torch.linalg.norm(self.lid.linear_velocity, dim=1)
        success = off & low & (speed <= self.rest_speed)
        if self.require_released:
            success = success & ~grasped
        return dict(success=success, lid_xy_dist=dist, lid_z=lid_p[:, 2], lid_off_pot=off, lid_low=low,
                    lid_lifted=lifted, lid_speed=speed, grasped=grasped)

    def strict_conditions(self, info: dict):
        return (criteria.upright(self.lid, 20.0) & criteria.at_rest(self.lid) & criteria.upright(self.pot)
                & (self.shift("pot") <= criteria.IN_PLACE_SHIFT))
