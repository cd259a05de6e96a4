"""bowl_in_plate: pick the grey bowl up and place it on the grey plate.

**Task description:** the Panda picks the grey bowl by its rim and sets it down on the
grey plate. Language: "Pick up the bowl and place it on the plate."

**Randomizations:**
- the bowl's and the plate's xy centres are uniform in the rectangle `spawn_x` x
  `spawn_y` (x in [-12, 12] cm, y in [-18, 18] cm), rejection-sampled until their
  footprints are at least `spawn_gap` (2 cm) apart; both stand upright with a uniform
  random yaw. The rectangle keeps both in the front camera's view (further back the
  resting hand hides them, further out the plate leaves the image) and in easy reach;
- the robot's rest pose gets Gaussian joint noise (`robot_init_qpos_noise`);
- with `distract=True`, 1-2 distractors (see `roboreel.tasks.distractors`).

**Success conditions:**
- the bowl's centre lies inside the plate's footprint in xy: at most the plate's radius
  minus `xy_margin` (0 cm) from the plate's centre;
- the bowl rests on top of the plate: its bottom is at least the plate's floor height
  minus `z_tolerance` (5 mm) and at most the plate's rim height plus `z_tolerance` above
  the plate's bottom (so a bowl on the table, or one held above the plate, fails);
- the bowl rests: the gripper no longer holds it (`require_released`, on by default) and
  it moves slower than `rest_speed` (5 cm/s). The paper says "on top of"; without these a
  bowl held at the right height, or one released and still falling, would count.

**Strict (`task.criterion=strict`):** the bowl sits upright (within 15 degrees) and at rest
(under 5 cm/s and 0.5 rad/s), the plate lies flat (within 10 degrees) within 5 cm of where
it started, and the arm no longer moving fast (every joint under `criteria.ARM_REST_SPEED`, 0.3 rad/s).

**Progress reported:** `bowl_xy_dist` (xy distance bowl-plate centres, m),
`bowl_height` (bowl bottom above the plate's bottom, m), `bowl_over_plate`,
`bowl_on_plate` (the two geometric conditions), `bowl_speed` (m/s), `grasped` (the
gripper holds the bowl).
"""

from __future__ import annotations

import numpy as np
import sapien
import torch

from roboreel.tasks import criteria
from roboreel.tasks.base import RoboReelEnv, register_task


def _default_bowl(scene, name, **kw):
    from roboreel.assets.meshes import build_bowl

    return build_bowl(scene, name, **kw)


def _default_plate(scene, name, **kw):
    from roboreel.assets.meshes import build_plate

    return build_plate(scene, name, **kw)


def yaw_pose(x: float, y: float, z: float, yaw: float) -> sapien.Pose:
    """An upright pose at (x, y, z) turned by `yaw` about world z."""
    return sapien.Pose(p=[x, y, z], q=[np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


def sample_apart(rng, radii, spawn_x, spawn_y, gap: float, max_tries: int = 1000) -> list[np.ndarray]:
    """Rejection-sample one xy per footprint radius in a rectangle, discs `gap` apart.

    Args:
        rng: the episode's numpy RandomState.
        radii: footprint radius of each object.
        spawn_x, spawn_y: (low, high) of the rectangle.
        gap: least free space between any two footprints.
        max_tries: attempts per object before giving up.
    """
    placed: list[np.ndarray] = []
    for r in radii:
        for _ in range(max_tries):
            p = np.array([rng.uniform(*spawn_x), rng.uniform(*spawn_y)])
            if all(np.linalg.norm(p - q) >= r + rq + gap for q, rq in zip(placed, radii, strict=False)):
                placed.append(p)
                break
        else:
            raise RuntimeError(f"could not place {len(radii)} objects apart in {spawn_x} x {spawn_y}")
    return placed


@register_task("bowl_in_plate", "RoboReel-BowlInPlate-v1", max_episode_steps=530, version=1)
class BowlInPlateEnv(RoboReelEnv):
    """Place the grey bowl on the grey plate."""

    def __init__(self, *args, xy_margin=0.0, z_tolerance=0.005, require_released=True,
                 rest_speed=0.05, spawn_x=(-0.12, 0.12), spawn_y=(-0.18, 0.18), spawn_gap=0.02, **kwargs):
        self.xy_margin, self.z_tolerance = xy_margin, z_tolerance
        self.require_released, self.rest_speed = require_released, rest_speed
        self.spawn_x, self.spawn_y, self.spawn_gap = tuple(spawn_x), tuple(spawn_y), spawn_gap
        super().__init__(*args, **kwargs)

    def _load_task_objects(self, options: dict) -> None:
        bowl = self.build_object("bowl", _default_bowl)
        plate = self.build_object("plate", _default_plate)
        self.bowl, self.bowl_spec = bowl.entity, bowl.spec
        self.plate, self.plate_spec = plate.entity, plate.spec

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        rng = self._episode_rng
        specs = (self.bowl_spec, self.plate_spec)
        spots = sample_apart(rng, [s.footprint_radius for s in specs], self.spawn_x, self.spawn_y, self.spawn_gap)
        for actor, spec, (x, y) in zip((self.bowl, self.plate), specs, spots, strict=True):
            actor.set_pose(yaw_pose(x, y, spec.rest_z, rng.uniform(-np.pi, np.pi)))

    def evaluate(self) -> dict:
        plate_extra = self.plate_spec.extra
        radius = plate_extra.get("radius", self.plate_spec.footprint_radius)
        floor = plate_extra.get("floor_height", 0.0)
        rim = plate_extra.get("rim_height", 2 * self.plate_spec.half_size[2])
        bowl_p, plate_p = self.bowl.pose.p, self.plate.pose.p
        dist = torch.linalg.norm(bowl_p[:, :2] - plate_p[:, :2], dim=1)
        height = (bowl_p[:, 2] - self.bowl_spec.rest_z) - (plate_p[:, 2] - self.plate_spec.rest_z)
        over = dist <= radius - self.xy_margin
        on = (height >= floor - self.z_tolerance) & (height <= rim + self.z_tolerance)
        grasped = self.agent.is_grasping(self.bowl)
        speed = torch.linalg.norm(self.bowl.linear_velocity, dim=1)
        success = over & on & (speed <= self.rest_speed)
        if self.require_released:
            success = success & ~grasped
        return dict(success=success, bowl_xy_dist=dist, bowl_height=height, bowl_over_plate=over,
                    bowl_on_plate=on, bowl_speed=speed, grasped=grasped)

    def strict_conditions(self, info: dict):
        return (criteria.upright(self.bowl, 15.0) & criteria.at_rest(self.bowl) & criteria.upright(self.plate)
                & (self.shift("plate") <= criteria.IN_PLACE_SHIFT))
