"""The rollout loop: one episode of one policy from one restored bank entry.

Kept thin on purpose (the runner's overhead over a bare ManiSkill loop is benchmarked):
it builds the observation, asks the policy, executes the returned action or chunk, and
turns exceptions into recorded failures instead of crashing the run.
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass, field

import numpy as np
import torch

from roboreel.policies.base import Episode, Policy
from roboreel.tasks.proprio import proprio_state

ACTION_DIM = 8
_NOT_PROGRESS = {"success", "fail", "elapsed_steps"}


@dataclass
class Outcome:
    """What happened in one episode (the record's simulator-side fields)."""

    success: bool = False
    success_once: bool = False
    steps: int = 0
    failure_reason: str | None = None
    error: str | None = None
    progress: dict = field(default_factory=dict)


def observe(env, obs, prev_action: np.ndarray, cameras) -> dict:
    """The policy's view: the 36-d state and the RGB images of the cameras it asked for."""
    images = {cam: obs["sensor_data"][f"{cam}_camera"]["rgb"][0].numpy() for cam in cameras}
    return {"proprio": proprio_state(env.unwrapped.agent, prev_action), "images": images}


def progress_of(info: dict) -> dict:
    """The partial progress `evaluate()` reported, as plain JSON values."""
    out = {}
    for k, v in info.items():
        if k in _NOT_PROGRESS:
            continue
        if isinstance(v, torch.Tensor):
            v = v.reshape(-1)[0].item() if v.numel() else None
        if isinstance(v, np.generic):
            v = v.item()
        if isinstance(v, float):
            v = round(v, 5)
        if v is None or isinstance(v, bool | int | float | str):
            out[k] = v
    return out


def _error(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc} | " + traceback.format_exc(limit=-2).strip().splitlines()[-1][:300]


def _checked(actions) -> np.ndarray:
    arr = np.atleast_2d(np.asarray(actions, dtype=np.float32))
    if arr.ndim != 2 or arr.shape[1] != ACTION_DIM or not np.isfinite(arr).all():
        raise ValueError(f"policy returned actions of shape {arr.shape} (finite 8-d actions or (N, 8) chunks expected)")
    return arr


def run_episode(env, policy: Policy, episode: Episode, obs, stop_on_success: bool = True) -> Outcome:
    """Run one episode from the already-restored state whose observation is `obs`."""
    out, info = Outcome(), {}
    prev = np.hstack([env.unwrapped.agent.robot.get_qpos()[0, :7].numpy(), 1.0]).astype(np.float32)
    try:
        policy.reset(episode)
    except Exception as exc:  # noqa: BLE001  (a crashed policy is a recorded failure)
        out.failure_reason, out.error = "policy_error", _error(exc)
        return out
    while True:
        try:
            chunk = _checked(policy.act(observe(env, obs, prev, policy.cameras)))
        except Exception as exc:  # noqa: BLE001
            out.failure_reason, out.error = "policy_error", _error(exc)
            break
        try:
            for action in chunk:
                obs, _, terminated, truncated, info = env.step(action)
                prev, out.steps = action, out.steps + 1
                success = bool(info["success"])
                out.success_once |= success
                if (terminated and stop_on_success) or truncated:
                    break
        except Exception as exc:  # noqa: BLE001
            out.failure_reason, out.error = "env_error", _error(exc)
            break
        if (terminated and stop_on_success) or truncated:
            break
    out.success = bool(info.get("success", False)) and out.failure_reason is None
    if out.failure_reason is None and not out.success:
        out.failure_reason = "timeout"
    out.progress = progress_of(info)
    return out
