"""toys_in_drawer: put the panda toy in the open bottom drawer, then close the drawer.

**Task description:** the white drawer cabinet (as in close_drawer) stands to the
robot's left with its bottom drawer pulled out; the panda soft toy sits on the table.
The Panda picks the toy up, puts it into the drawer and pushes the drawer closed.
Language: "Pick up the panda toy and place it in the drawer, then close the drawer."

**Randomizations:**
- the bottom drawer's opening is uniform in `open_frac_range` (80-95 %) of its travel, so
  the drawer's exposed part holds the toy and the gripper;
- the cabinet's root xy is `cabinet_xy` plus up to `cabinet_xy_jitter` (2 cm) per axis,
  its yaw `cabinet_yaw_deg` (60, see close_drawer) plus up to `cabinet_yaw_jitter_deg`;
- the toy's xy is uniform in the box `toy_spawn_x` x `toy_spawn_y`, rejection-sampled
  until its footprint disc clears the disc covering the cabinet and its open drawer; it
  sits upright with a uniform random yaw;
- the robot's rest pose gets Gaussian joint noise (`robot_init_qpos_noise`);
- with `distract=True`, 1-2 distractors in the front camera's view, 25 cm from the toy
  and clear of the cabinet-and-drawer disc by 2 cm (see `roboreel.tasks.distractors`).

**Success conditions:** all of
- the toy's xy lies inside the drawer's inner box (in the drawer's live frame), at least
  `inside_margin` from its walls;
- the toy's z lies between the floors of the two lowest drawers;
- the drawer is pushed in by at least `close_fraction` (half) of its opening at reset
  (snapshot when `reset` returns, so restored bank entries measure the same).

**Strict (`task.criterion=strict`):** the toy rests in the drawer (under 5 cm/s and 0.5
rad/s), and the drawer is closed to within `closed_within` (2 cm) of its stop and at rest
(under 2 cm/s), and the arm no longer moving fast (every joint under `criteria.ARM_REST_SPEED`, 0.3 rad/s).

**Progress reported:** `toy_in_drawer` (the xy and z conditions), `toy_z` (m),
`drawer_closed_frac`, `drawer_opening`, `drawer_initial_opening`.
"""

from __future__ import annotations

import numpy as np
import sapien
import torch

from roboreel.tasks import criteria
from roboreel.tasks.base import RoboReelEnv, register_task
from roboreel.tasks.close_drawer import DrawerCabinetMixin, yaw_pose


def _default_panda_toy(scene, name, **kw):
    from roboreel.assets.toys import build_panda_toy

    return build_panda_toy(scene, name, **kw)


@register_task("toys_in_drawer", "RoboReel-ToysInDrawer-v1", max_episode_steps=980, version=1)
class ToysInDrawerEnv(DrawerCabinetMixin, RoboReelEnv):
    """Put the panda toy into the open bottom drawer and push the drawer in by half."""

    def __init__(self, *args, close_fraction=0.5, inside_margin=0.0, open_frac_range=(0.8, 0.95),
                 cabinet_xy=(0.05, 0.3), cabinet_xy_jitter=0.02, cabinet_yaw_deg=60.0,
                 cabinet_yaw_jitter_deg=8.0, toy_spawn_x=(-0.15, 0.12), toy_spawn_y=(-0.25, -0.08),
                 closed_within=0.02, drawer_rest_speed=0.02, **kwargs):
        self.close_fraction, self.inside_margin = close_fraction, inside_margin
        self.closed_within, self.drawer_rest_speed = closed_within, drawer_rest_speed
        self.open_frac_range = tuple(open_frac_range)
        self.cabinet_xy, self.cabinet_xy_jitter = tuple(cabinet_xy), cabinet_xy_jitter
        self.cabinet_yaw_deg, self.cabinet_yaw_jitter_deg = cabinet_yaw_deg, cabinet_yaw_jitter_deg
        self.toy_spawn_x, self.toy_spawn_y = tuple(toy_spawn_x), tuple(toy_spawn_y)
        super().__init__(*args, **kwargs)

    def _load_task_objects(self, options: dict) -> None:
        self._load_cabinet()
        built = self.build_object("panda_toy", _default_panda_toy)
        self.toy, self.toy_spec = built.entity, built.spec

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        self._place_cabinet()
        rng = self._episode_rng
        (centre, radius), toy_r = self.cabinet_footprint(), self.toy_spec.footprint_radius
        for _ in range(500):
            xy = np.array([rng.uniform(*self.toy_spawn_x), rng.uniform(*self.toy_spawn_y)])
            if np.linalg.norm(xy - centre) >= radius + toy_r:
                break
        else:
            raise RuntimeError("no toy position clear of the cabinet: widen toy_spawn_x / toy_spawn_y")
        yaw = rng.uniform(-np.pi, np.pi)
        self.toy.set_pose(yaw_pose(xy[0], xy[1], self.toy_spec.rest_z, yaw))
        self.toy.set_linear_velocity(torch.zeros(1, 3))
        self.toy.set_angular_velocity(torch.zeros(1, 3))

    def _task_footprints(self):
        toy = self.toy.pose.p[0, :2].cpu().numpy()
        return [self.cabinet_footprint(), (toy, self.toy_spec.footprint_radius)]

    def toy_in_drawer(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Whether the toy is in the drawer, and the toy's z (batched).

        In the drawer: xy inside the drawer's inner box (live drawer frame) and z between
        the floors of the two lowest drawers.
        """
        extra = self.cabinet_spec.extra
        box = extra["drawer_inner_boxes"][self.drawer_link.name]
        centre, half = torch.tensor(box["center"]), torch.tensor(box["half_size"])
        local = (self.drawer_link.pose.inv() * self.toy.pose).p
        inside = ((local[:, :2] - centre[:2]).abs() <= half[:2] - self.inside_margin).all(dim=1)
        lo, hi = (self.cabinet.pose * sapien.Pose(p=[0.0, 0.0, z]) for z in extra["lowest_drawer_z"])
        toy_z = self.toy.pose.p[:, 2]
        return inside & (toy_z > lo.p[:, 2]) & (toy_z < hi.p[:, 2]), toy_z

    def evaluate(self) -> dict:
        in_drawer, toy_z = self.toy_in_drawer()
        closed = self.drawer_closed_frac()
        return dict(success=in_drawer & (closed >= self.close_fraction), toy_in_drawer=in_drawer,
                    toy_z=toy_z, drawer_closed_frac=closed, drawer_opening=self.drawer_opening(),
                    drawer_initial_opening=self.initial_opening.clone())

    def strict_conditions(self, info: dict):
        return criteria.at_rest(self.toy) & self.drawer_shut()
