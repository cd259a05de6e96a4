"""The executor's view of the simulation: B sub-envs restored, observed and stepped together.

`SimEnvs` is the contract. `CPUEnvs` holds B ManiSkill CPU envs (B = 1 in the serial and
workers executors) and steps only the sub-envs still in an episode. `GPUEnvs` (in
`roboreel.protocol.gpu`) is one ManiSkill env with `num_envs = B` on the GPU simulation.
Observations are assembled only as the policy declares them (`Policy.observations`), and
with `sensors_on_demand` envs (`eval.camera_render=on_demand`) a sub-env's cameras are
rendered only when `observe` or `views` reads them at a state, once: a step leaves them out.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from roboreel.banks.bank import BankEntry, restore
from roboreel.config import build
from roboreel.policies.base import EnvSpec
from roboreel.protocol.identity import horizon, suite_distract
from roboreel.protocol.videos import render_camera_size, saved_videos
from roboreel.tasks.proprio import PROPRIO_DIM, proprio_state

_NOT_PROGRESS = {"success", "fail", "elapsed_steps"}


def _scalar(v, i: int = 0):
    """Sub-env i's value of an info entry, as a plain JSON value (or None)."""
    if isinstance(v, torch.Tensor):
        v = v.reshape(-1)[i].item() if v.numel() > i else (v.reshape(-1)[0].item() if v.numel() else None)
    if isinstance(v, np.ndarray):
        v = v.reshape(-1)[i].item() if v.size > i else None
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float):
        v = round(v, 5)
    return v if v is None or isinstance(v, bool | int | float | str) else None


def progress_of(info: dict, i: int = 0) -> dict:
    """The partial progress `evaluate()` reported for sub-env i, as plain JSON values."""
    out = {}
    for k, v in info.items():
        if k in _NOT_PROGRESS:
            continue
        value = _scalar(v, i)
        if value is not None or v is None:
            out[k] = value
    return out


def state_sha256(state: dict, i: int = 0, skip=frozenset()) -> str:
    """Digest of sub-env i's simulator state (ManiSkill's nested state dict, float32 bytes), without
    the keys in `skip` ("actors/distractor_1": a stand-in the sub-env does not hold)."""
    h = hashlib.sha256()

    def walk(prefix: str, node) -> None:
        for key in sorted(node):
            value = node[key]
            if isinstance(value, dict):
                walk(f"{prefix}{key}/", value)
            elif f"{prefix}{key}" in skip:
                continue
            else:
                h.update(f"{prefix}{key}".encode())
                h.update(np.ascontiguousarray(value[i].detach().cpu().numpy(), dtype=np.float32).tobytes())

    walk("", state)
    return h.hexdigest()


def object_poses(env, i: int = 0) -> dict[str, np.ndarray]:
    """Each task object's pose (x, y, z, qw, qx, qy, qz) in sub-env i (an articulation: its root)."""
    out = {}
    for key, built in env.task_objects.items():
        entity = getattr(built.entity, "root", built.entity)
        out[key] = entity.pose.raw_pose[i].detach().cpu().numpy().astype(np.float32)
    return out


@runtime_checkable
class SimEnvs(Protocol):
    """What the rollout loop, the worker and the video writer call on B sub-envs (`CPUEnvs`,
    `GPUEnvs`; tests/test_contracts.py checks both). `i` is a sub-env's index; `env_idx` several.
    A class may add ``step_one(i, action)``: the loop's fast path when one sub-env runs alone."""

    num_envs: int
    cameras: tuple[str, ...]
    sim_backend: str  # ManiSkill's backend, recorded with every rollout

    def spec(self, task: str, max_episode_steps: int) -> EnvSpec:
        """What the policy is told at `setup`."""

    def unwrapped(self, i: int):
        """Sub-env i's ManiSkill env (a privileged policy's, the worker's checks)."""

    def restore(self, env_idx: Sequence[int], entries: Sequence[BankEntry]) -> None:
        """Put sub-envs `env_idx` in the start states of bank `entries`."""

    def qpos_action(self, i: int) -> np.ndarray:
        """The action that holds sub-env i's arm where it is, gripper open."""

    def observe(self, env_idx: Sequence[int], wants: Sequence[str], prev_actions: np.ndarray) -> dict:
        """The batched observation of `env_idx`, only the keys in `wants` (`Policy.observations`)."""

    def views(self, env_idx: Sequence[int]) -> dict[str, np.ndarray]:
        """What a rollout video films, view -> (B, H, W, 3) uint8."""

    def step(self, actions: dict[int, np.ndarray]) -> dict:
        """{i: (success, terminated, truncated) or the exception sub-env i raised}; others hold still."""

    def final_success(self, i: int) -> bool:
        """The task's success as sub-env i's rollout ended."""

    def progress(self, i: int) -> dict:
        """The partial progress the task reported for sub-env i, as plain JSON values."""

    def shown_task_success(self, i: int, task: str) -> bool | None:
        """`task`'s success on sub-env i's final state, or None where its scene cannot judge it."""

    def final_state_sha256(self, i: int) -> str:
        """A digest of sub-env i's final simulator state."""

    def close(self) -> None:
        """Release the envs."""


class CPUEnvs:
    """B independent ManiSkill CPU envs behind the batched calls.

    Args:
        envs: gym envs made by `roboreel.tasks.make_env` (one sub-env each).
        cameras: the cameras rendered for the policy.
    """

    sim_backend = "physx_cpu"

    def __init__(self, envs: Sequence, cameras: Sequence[str] = ()):
        self.envs, self.cameras = list(envs), tuple(cameras)
        self.num_envs = len(self.envs)
        self._obs: list = [None] * self.num_envs
        self._info: list[dict] = [{} for _ in self.envs]

    def spec(self, task: str, max_episode_steps: int) -> EnvSpec:
        env = self.envs[0]
        u = env.unwrapped
        w, h = u.camera_size
        return EnvSpec(num_envs=self.num_envs, action_low=env.action_space.low.copy(),
                       action_high=env.action_space.high.copy(), proprio_dim=PROPRIO_DIM, cameras=self.cameras,
                       image_size=(w, h), device="cpu", control_freq=int(u.control_freq), task=task,
                       max_episode_steps=max_episode_steps, robot_uids=str(u.robot_uids),
                       objects={k: b.spec for k, b in u.task_objects.items()})

    def unwrapped(self, i: int):
        return self.envs[i].unwrapped

    def restore(self, env_idx: Sequence[int], entries: Sequence[BankEntry]) -> None:
        for i, entry in zip(env_idx, entries, strict=True):
            self._obs[i], self._info[i] = restore(self.envs[i], entry)

    def qpos_action(self, i: int) -> np.ndarray:
        """The action that holds sub-env i's arm where it is, gripper open (the start's 'previous action')."""
        qpos = self.envs[i].unwrapped.agent.robot.get_qpos()[0, :7].cpu().numpy()
        return np.hstack([qpos, 1.0]).astype(np.float32)

    def observe(self, env_idx: Sequence[int], wants: Sequence[str], prev_actions: np.ndarray) -> dict:
        """The batched observation of sub-envs `env_idx`: only the keys in `wants`."""
        out: dict = {}
        if "proprio" in wants:
            out["proprio"] = np.stack([proprio_state(self.envs[i].unwrapped.agent, prev_actions[b])
                                       for b, i in enumerate(env_idx)])
        if "images" in wants and self.cameras:
            sensors = [self.sensors(i) for i in env_idx]
            out["images"] = {cam: np.stack([s[f"{cam}_camera"]["rgb"][0].numpy() for s in sensors])
                             for cam in self.cameras}
        if "keypoints" in wants:
            from roboreel.demos.synth import keypoints_now

            out["keypoints"] = np.stack([keypoints_now(self.envs[i].unwrapped)[2] for i in env_idx])
        if "object_poses" in wants:
            poses = [object_poses(self.envs[i].unwrapped) for i in env_idx]
            out["object_poses"] = {k: np.stack([p[k] for p in poses]) for k in poses[0]}
        return out

    def views(self, env_idx: Sequence[int]) -> dict[str, np.ndarray]:
        """What a rollout video films in sub-envs `env_idx`, view -> (B, H, W, 3) uint8: the policy's
        cameras as last observed, or, for a policy that reads none, the env's render camera (front pose)."""
        if self.cameras:
            sensors = [self.sensors(i) for i in env_idx]
            return {cam: np.stack([s[f"{cam}_camera"]["rgb"][0].numpy() for s in sensors]) for cam in self.cameras}
        from roboreel.protocol.videos import RENDER_VIEW

        return {RENDER_VIEW: np.stack([self.envs[i].unwrapped.render_rgb_array()[0].cpu().numpy() for i in env_idx])}

    def sensors(self, i: int) -> dict:
        """Sub-env i's sensor data at its current state, rendered at the first read since its last step
        or restore (kept in that observation, which the next step replaces)."""
        obs = self._obs[i]
        data = obs.get("sensor_data")
        if data is None:
            data = obs["sensor_data"] = self.envs[i].unwrapped.capture_sensors()
        return data

    def step(self, actions: dict[int, np.ndarray]) -> dict:
        """Step sub-env i with actions[i], for each i given; {i: (success, terminated, truncated)}, or
        the exception a sub-env raised (its rollout alone becomes an env_error). Others do not move."""
        return {i: self.step_one(i, action) for i, action in actions.items()}

    def step_one(self, i: int, action: np.ndarray):
        """Step sub-env i alone: (success, terminated, truncated), or the exception it raised."""
        try:
            self._obs[i], _, terminated, truncated, self._info[i] = self.envs[i].step(action)
            # ManiSkill's terminated is success | fail (sapien_env.step), so success is read only
            # when terminated: one torch-to-bool a step fewer (~30 us on cold caches)
            if terminated:
                return bool(self._info[i]["success"]), True, bool(truncated)
            return False, False, bool(truncated)
        except Exception as exc:  # noqa: BLE001  (recorded, the other sub-envs go on)
            return exc

    def final_success(self, i: int) -> bool:
        return bool(self._info[i].get("success", False))

    def progress(self, i: int) -> dict:
        return progress_of(self._info[i])

    def shown_task_success(self, i: int, task: str) -> bool | None:
        """`task`'s success (the run's criterion) on sub-env i's final state, or None where its scene cannot judge it."""
        u = self.envs[i].unwrapped
        if task not in u.judged_tasks():
            return None
        return bool(u.judge(task, self._info[i])[0])

    def final_state_sha256(self, i: int) -> str:
        return state_sha256(self.envs[i].unwrapped.get_state_dict())

    def close(self) -> None:
        for env in self.envs:
            env.close()


def build_env(cfg: DictConfig, cameras, **overrides):
    """The task's env as the config describes it (one CPU sub-env unless overridden)."""
    assets = {k: build(v) for k, v in (cfg.task.assets or {}).items()}
    env_kwargs = OmegaConf.to_container(cfg.task.env_kwargs, resolve=True)
    filmed = saved_videos(cfg) > 0
    if filmed and not cameras:
        # A policy that reads no image is filmed by the render camera: small, not ManiSkill's 512 px.
        env_kwargs["human_render_camera_configs"] = render_camera_size(cfg.env.camera_width, cfg.env.camera_height)
    overrides.setdefault("render", bool(cameras) or filmed)
    overrides.setdefault("sensors_on_demand", camera_render(cfg) == "on_demand")
    return build(cfg.env, task=cfg.task.id, cameras=list(cameras), distract=suite_distract(cfg.suite),
                 max_episode_steps=horizon(cfg), criterion=OmegaConf.select(cfg, "task.criterion", default="paper"),
                 env_kwargs=env_kwargs, assets=assets, **overrides)


CAMERA_RENDERS = ("on_demand", "every_step")


def camera_render(cfg: DictConfig) -> str:
    """`eval.camera_render`: `on_demand` (the cameras are rendered when the policy, a filmed rollout or
    the recorder reads them) or `every_step` (ManiSkill's way: the reference the first is tested against)."""
    value = str(OmegaConf.select(cfg, "eval.camera_render", default="on_demand"))
    if value not in CAMERA_RENDERS:
        raise ValueError(f"eval.camera_render={value!r}: expected one of {', '.join(CAMERA_RENDERS)}")
    return value
