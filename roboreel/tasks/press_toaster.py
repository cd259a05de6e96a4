"""press_toaster: press the toaster's lever down to the bottom.

**Task description:** a two-slot toaster stands on the table; its lever rides a vertical
prismatic slider on one end face and a return spring holds it up. The Panda presses the
lever all the way down. Language: "Press the toaster down to the bottom."

**Randomizations:**
- the toaster's root xy is uniform in the box `spawn_x` x `spawn_y`, rejection-sampled
  so that its outline stays `gripper_keep_out` (7 cm) clear of the TCP's xy at the rest
  pose (the open fingers rest about at the toaster's top height); its yaw is
  `toaster_yaw_deg` (90: the lever's face, local -x, turned to -y, towards the table
  centre, where both the front camera across the table and the robot see it; facing the
  robot the lever hides behind the toaster from that camera) plus up to
  `toaster_yaw_jitter_deg` (20 degrees) either way;
- the lever starts up (at rest against its upper limit);
- the robot's rest pose gets Gaussian joint noise (`robot_init_qpos_noise`);
- with `distract=True`, 1-2 distractors (see `roboreel.tasks.distractors`).

**Success conditions:**
- the lever's slider joint has travelled down at least `press_fraction` (80 %) of its
  range (its joint limits). The spring pushes the lever back up when released, so the
  press must be held when success is checked.

**Strict (`task.criterion=strict`):** the lever has been held at or below `press_fraction`
of its travel for `hold_seconds` (0.5 s, 15 control steps in a row), and the arm no longer moving fast (every joint under `criteria.ARM_REST_SPEED`, 0.3 rad/s): a lever
knocked down for a frame by a swinging arm springs back up.

**Progress reported:** `lever_pressed_frac` (fraction of the range travelled down),
`lever_travel` (travel down, m).
"""

from __future__ import annotations

import math

import numpy as np
import torch

from roboreel.tasks.base import RoboReelEnv, register_task
from roboreel.tasks.close_drawer import yaw_pose


def _default_toaster(scene, name, **kw):
    from roboreel.assets.articulations import build_toaster

    return build_toaster(scene, name, **kw)


@register_task("press_toaster", "RoboReel-PressToaster-v1", max_episode_steps=230, version=1)
class PressToasterEnv(RoboReelEnv):
    """Press the toaster's spring-loaded lever down by 80 % of its travel."""

    def __init__(self, *args, press_fraction=0.8, spawn_x=(-0.06, 0.1), spawn_y=(0.16, 0.3),
                 toaster_yaw_deg=90.0, toaster_yaw_jitter_deg=20.0, gripper_keep_out=0.07, hold_seconds=0.5,
                 **kwargs):
        self.press_fraction, self.gripper_keep_out = press_fraction, gripper_keep_out
        self.hold_seconds, self.held_steps = hold_seconds, None
        self.spawn_x, self.spawn_y = tuple(spawn_x), tuple(spawn_y)
        self.toaster_yaw_deg, self.toaster_yaw_jitter_deg = toaster_yaw_deg, toaster_yaw_jitter_deg
        super().__init__(*args, **kwargs)

    def _load_task_objects(self, options: dict) -> None:
        built = self.build_object("toaster", _default_toaster)
        self.toaster, self.toaster_spec = built.entity, built.spec
        extra = self.toaster_spec.extra
        self.lever_joint = self.toaster.active_joints_map[extra["lever_joint"]]
        self.lever_link = self.toaster.links_map[extra["lever_link"]]
        self._lever_q_index = self.toaster.active_joints.index(self.lever_joint)

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        x, y, yaw = self._sample_toaster_pose()
        self.toaster.set_pose(yaw_pose(x, y, self.toaster_spec.rest_z, yaw))
        up = self._lever_up_q()
        qpos = torch.zeros(1, len(self.toaster.active_joints))
        qpos[0, self._lever_q_index] = up
        self.toaster.set_qpos(qpos)
        self.toaster.set_qvel(torch.zeros_like(qpos))

    def _sample_toaster_pose(self, max_tries: int = 200) -> tuple[float, float, float]:
        """Rejection-sample the toaster's (x, y, yaw) clear of the gripper at rest."""
        rng = self._episode_rng
        tcp = self.agent.tcp.pose.sp.p[:2]
        for _ in range(max_tries):
            x, y = rng.uniform(*self.spawn_x), rng.uniform(*self.spawn_y)
            yaw = np.deg2rad(self.toaster_yaw_deg + rng.uniform(-1, 1) * self.toaster_yaw_jitter_deg)
            if self._outline_distance(tcp, x, y, yaw) >= self.gripper_keep_out:
                return x, y, yaw
        raise RuntimeError("no toaster pose clear of the gripper: widen spawn_x / spawn_y")

    def _outline_distance(self, point, x: float, y: float, yaw: float) -> float:
        """xy distance from `point` to the toaster's outline (body and lever) at (x, y, yaw)."""
        c, s = np.cos(yaw), np.sin(yaw)
        dx, dy = point[0] - x, point[1] - y
        local = np.array([c * dx + s * dy, -s * dx + c * dy])
        hx, hy = self.toaster_spec.half_size[:2]
        knob = self.toaster_spec.extra["knob_center"][0] - self.toaster_spec.extra["knob_half_size"][0]
        lo, hi = np.array([min(-hx, knob), -hy]), np.array([hx, hy])
        return float(np.linalg.norm(np.maximum(0.0, np.maximum(lo - local, local - hi))))

    def _lever_up_q(self) -> float:
        """The joint position of the lever at the top of its range."""
        lo, hi = (float(v) for v in self.lever_joint.limits[0])
        return lo if self.toaster_spec.extra["lever_down_sign"] > 0 else hi

    def lever_pressed_frac(self) -> torch.Tensor:
        """Fraction of the slider's range the lever has travelled down (batched)."""
        lo, hi = self.lever_joint.limits[0]
        q = self.toaster.get_qpos()[:, self._lever_q_index]
        down = (q - self._lever_up_q()) * self.toaster_spec.extra["lever_down_sign"]
        return down / (hi - lo)

    def evaluate(self) -> dict:
        frac = self.lever_pressed_frac()
        lo, hi = self.lever_joint.limits[0]
        return dict(success=frac >= self.press_fraction, lever_pressed_frac=frac,
                    lever_travel=frac * (hi - lo))

    def strict_conditions(self, info: dict):
        if self.held_steps is None:  # the reset inside __init__, before any episode
            return torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)
        return self.held_steps >= self.hold_steps

    @property
    def hold_steps(self) -> int:
        return int(math.ceil(self.hold_seconds * self.control_freq - 1e-9))

    def _on_episode_start(self) -> None:
        super()._on_episode_start()
        self.held_steps = torch.zeros(self.num_envs, dtype=torch.int32, device=self.device)

    def _after_control_step(self) -> None:
        super()._after_control_step()
        pressed = self.lever_pressed_frac() >= self.press_fraction
        self.held_steps = torch.where(pressed, self.held_steps + 1, torch.zeros_like(self.held_steps))
