"""The two readings of success a task can be judged by (`task.criterion`).

- `paper`: the paper's criterion as its task table words it, plus only the conditions a
  measured exploit forced (each in the task's sheet and the table footnote).
- `strict`: the intended behaviour. Measured on the shipped tables, a flailing arm meets
  several paper criteria (random: close_drawer 71.7 %, push_cube 38.3 % on ND), so strict
  asks for the end state a person would call done: objects at rest, upright and in place,
  the press held, and the arm no longer moving fast.

A task's `strict_conditions(info)` returns what strict adds on top of its paper success;
`RoboReelEnv.get_info` combines them, so strict success always implies paper success.
Both readings are reported every step (`success_paper`, `success_strict`); `success`
(what ends an episode and what is recorded) is the declared one.
"""

from __future__ import annotations

import numpy as np
import torch

CRITERIA = ("paper", "strict")
# Bumped whenever a strict threshold or condition changes: it is in the config hash of
# every strict run, so records judged by older conditions are never mixed with new ones.
STRICT_VERSION = 1

# No strict success while any arm joint turns faster than this (rad/s). A uniform random
# policy re-targets every joint each step, so its arm almost never drops below it; an arm
# that has finished its motion and holds still (the oracle after its last waypoint, with
# 0.01 rad noise on its targets) settles below it within a few steps. At the Panda's reach
# (about 0.8 m from the shoulder) 0.3 rad/s is at most about 25 cm/s at the hand.
ARM_REST_SPEED = 0.3
# Objects at rest: the paper's own 5 cm/s (open_lid, bowl_in_plate), and 0.5 rad/s spin.
REST_SPEED, REST_SPIN = 0.05, 0.5
# A container upright: its own up axis within this of the world's.
UPRIGHT_DEG = 10.0
# A container in place: no further than this (m, xy) from where the episode started it.
IN_PLACE_SHIFT = 0.05


def check_criterion(criterion: str) -> str:
    if criterion not in CRITERIA:
        raise ValueError(f"unknown success criterion {criterion!r}; known: {', '.join(CRITERIA)} "
                         "(set task.criterion=paper or task.criterion=strict)")
    return criterion


def up_z(actor) -> torch.Tensor:
    """The world z component of the actor's own up (+z) axis, batched (1 = upright)."""
    _, x, y, _ = actor.pose.q.unbind(dim=1)
    return 1.0 - 2.0 * (x * x + y * y)


def upright(actor, max_tilt_deg: float = UPRIGHT_DEG) -> torch.Tensor:
    return up_z(actor) >= float(np.cos(np.deg2rad(max_tilt_deg)))


def face_down(actor, max_tilt_deg: float = UPRIGHT_DEG) -> torch.Tensor:
    """A box resting on one of its faces (any one): some body axis within the tilt of world z."""
    w, x, y, z = actor.pose.q.unbind(dim=1)
    # The third row of the rotation matrix: world z in body coordinates.
    row = torch.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], dim=1)
    return row.abs().max(dim=1).values >= float(np.cos(np.deg2rad(max_tilt_deg)))


def at_rest(actor, speed: float = REST_SPEED, spin: float = REST_SPIN) -> torch.Tensor:
    lin = torch.linalg.norm(actor.linear_velocity, dim=1)
    ang = torch.linalg.norm(actor.angular_velocity, dim=1)
    return (lin <= speed) & (ang <= spin)


def arm_speed(agent) -> torch.Tensor:
    """The fastest arm joint's speed (rad/s), batched; the fingers are not counted."""
    return agent.robot.get_qvel()[:, :7].abs().max(dim=1).values
