"""close_drawer: push the white cabinet's open bottom drawer closed.

**Task description:** the white drawer cabinet stands on the table to the robot's left,
its front turned towards the robot and the table centre, with its bottom drawer pulled
out. The Panda pushes the drawer back in. Language: "Close the bottom drawer."

**Randomizations:**
- the bottom drawer's opening is uniform in `open_frac_range` (55-90 %) of its travel;
- the cabinet's root xy is `cabinet_xy` plus a uniform offset of up to `cabinet_xy_jitter`
  (2 cm) per axis, its yaw `cabinet_yaw_deg` plus up to `cabinet_yaw_jitter_deg` (8
  degrees). The nominal yaw of 60 degrees turns the front (local -x) half way between
  the robot and the table centre: squarely facing the robot, the cabinet would hide its
  drawer from the front camera across the table; turned fully sideways (90 degrees), the
  Panda's forearm hits the cabinet's top drawers while it pushes;
- the robot's rest pose gets Gaussian joint noise (`robot_init_qpos_noise`);
- with `distract=True`, 1-2 distractors (see `roboreel.tasks.distractors`), in the
  front camera's view and clear of the disc that covers the cabinet and its open drawer
  (radius about 30 cm) by 2 cm.

**Success conditions:**
- the drawer is pushed in by at least `close_fraction` (half) of its open range, the
  open range being the drawer's opening at reset. The opening is snapshot when `reset`
  returns, so an episode restored from a bank entry (`reset_to_env_states`, which skips
  `_initialize_task`) measures against the same value as the seeded reset it came from.

**Strict (`task.criterion=strict`):** the drawer is closed to within `closed_within` (2 cm)
of its stop and at rest (under `drawer_rest_speed`, 2 cm/s), and the arm no longer moving fast (every joint under `criteria.ARM_REST_SPEED`, 0.3 rad/s). Measured: the
random policy meets the paper's "half of its opening" on 72 % of the ND bank by swiping
the drawer.

**Progress reported:** `drawer_opening` (current opening, m), `drawer_initial_opening`
(opening at reset, m), `drawer_closed_frac` (fraction of the initial opening pushed in).
"""

from __future__ import annotations

import numpy as np
import sapien
import torch

from roboreel.tasks.base import RoboReelEnv, register_task


def _default_cabinet(scene, name, **kw):
    from roboreel.assets.articulations import build_drawer_cabinet

    return build_drawer_cabinet(scene, name, **kw)


def yaw_pose(x: float, y: float, z: float, yaw: float) -> sapien.Pose:
    """A pose at (x, y, z) turned by `yaw` (rad) about world z."""
    return sapien.Pose(p=[x, y, z], q=[np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


class DrawerCabinetMixin:
    """The cabinet shared by the drawer tasks: placing it, and measuring its task drawer.

    The host env sets `cabinet`, `cabinet_spec`, `cabinet_xy`, `cabinet_xy_jitter`,
    `cabinet_yaw_deg`, `cabinet_yaw_jitter_deg`, `open_frac_range`, and for the strict
    criterion `closed_within` and `drawer_rest_speed`.
    """

    def _load_cabinet(self) -> None:
        built = self.build_object("cabinet", _default_cabinet)
        self.cabinet, self.cabinet_spec = built.entity, built.spec
        self.drawer_joint = self.cabinet.active_joints_map[self.cabinet_spec.extra["task_drawer_joint"]]
        self.drawer_link = self.cabinet.links_map[self.cabinet_spec.extra["task_drawer_link"]]
        self._drawer_q_index = self.cabinet.active_joints.index(self.drawer_joint)
        self.initial_opening = torch.zeros(self.num_envs, device=self.device)

    def _place_cabinet(self) -> None:
        """Jitter the cabinet's pose and pull the task drawer out (other drawers closed)."""
        rng = self._episode_rng
        jx, jy = rng.uniform(-self.cabinet_xy_jitter, self.cabinet_xy_jitter, size=2)
        yaw = np.deg2rad(self.cabinet_yaw_deg + rng.uniform(-1, 1) * self.cabinet_yaw_jitter_deg)
        x, y = self.cabinet_xy
        self.cabinet.set_pose(yaw_pose(x + jx, y + jy, self.cabinet_spec.rest_z, yaw))
        lo, hi = (float(v) for v in self.drawer_joint.limits[0])
        opening = lo + rng.uniform(*self.open_frac_range) * (hi - lo)
        qpos = torch.zeros(1, len(self.cabinet.active_joints))
        qpos[0, self._drawer_q_index] = opening
        self.cabinet.set_qpos(qpos)
        self.cabinet.set_qvel(torch.zeros_like(qpos))
        self.initial_opening = self.drawer_opening().clone()

    def _on_episode_start(self) -> None:
        """Snapshot the drawer's opening when reset returns (also after `reset_to_env_states`)."""
        super()._on_episode_start()
        self.initial_opening = self.drawer_opening().clone()

    def drawer_opening(self) -> torch.Tensor:
        """The task drawer's current opening (joint position, m), batched."""
        return self.cabinet.get_qpos()[:, self._drawer_q_index]

    def drawer_closed_frac(self) -> torch.Tensor:
        """Fraction of the reset opening that has been pushed in (1 = fully closed)."""
        start = self.initial_opening.clamp(min=1e-6)
        return (self.initial_opening - self.drawer_opening()) / start

    def drawer_shut(self) -> torch.Tensor:
        """Strict: the task drawer within `closed_within` of its stop and at rest (batched)."""
        lo = float(self.drawer_joint.limits[0][0])
        speed = self.cabinet.get_qvel()[:, self._drawer_q_index].abs()
        return (self.drawer_opening() - lo <= self.closed_within) & (speed <= self.drawer_rest_speed)

    def cabinet_footprint(self) -> tuple[np.ndarray, float]:
        """The xy disc covering the cabinet and its pulled-out drawer, from the live state."""
        extra, half = self.cabinet_spec.extra, np.asarray(self.cabinet_spec.half_size)
        root = self.cabinet.pose.sp
        bar = sapien.Pose(p=list(extra["handle_centers"][self.drawer_link.name]))
        handle_x = (root.inv() * self.drawer_link.pose.sp * bar).p[0] - 0.01  # ~ the bar's outer face
        x_lo, x_hi = min(handle_x, -half[0]), half[0]
        centre = root * sapien.Pose(p=[(x_lo + x_hi) / 2, 0.0, 0.0])
        return centre.p[:2], float(np.hypot((x_hi - x_lo) / 2, half[1]))


@register_task("close_drawer", "RoboReel-CloseDrawer-v1", max_episode_steps=370, version=1)
class CloseDrawerEnv(DrawerCabinetMixin, RoboReelEnv):
    """Push the open bottom drawer of the white cabinet in by half its opening."""

    def __init__(self, *args, close_fraction=0.5, open_frac_range=(0.55, 0.9),
                 cabinet_xy=(0.05, 0.3), cabinet_xy_jitter=0.02, cabinet_yaw_deg=60.0,
                 cabinet_yaw_jitter_deg=8.0, closed_within=0.02, drawer_rest_speed=0.02, **kwargs):
        self.close_fraction = close_fraction
        self.closed_within, self.drawer_rest_speed = closed_within, drawer_rest_speed
        self.open_frac_range = tuple(open_frac_range)
        self.cabinet_xy, self.cabinet_xy_jitter = tuple(cabinet_xy), cabinet_xy_jitter
        self.cabinet_yaw_deg, self.cabinet_yaw_jitter_deg = cabinet_yaw_deg, cabinet_yaw_jitter_deg
        super().__init__(*args, **kwargs)

    def _load_task_objects(self, options: dict) -> None:
        self._load_cabinet()

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        self._place_cabinet()

    def _task_footprints(self):
        return [self.cabinet_footprint()]

    def evaluate(self) -> dict:
        closed = self.drawer_closed_frac()
        return dict(success=closed >= self.close_fraction, drawer_closed_frac=closed,
                    drawer_opening=self.drawer_opening(),
                    drawer_initial_opening=self.initial_opening.clone())

    def strict_conditions(self, info: dict):
        return self.drawer_shut()
