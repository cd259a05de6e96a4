"""`eval.executor=gpu`: a run's rollouts as the sub-envs of one ManiSkill GPU env.

`GPUEnvs` gives the rollout loop the same calls as `CPUEnvs` over one env made with
`sim_backend="physx_cuda"` and `num_envs = rollouts`: each sub-env is restored from its
own bank entry (one batched `reset_to_env_states` over the stacked entry states), the
policy sees one batch per step, and a finished sub-env holds its last action (the GPU
steps every sub-scene) while the loop ignores it.

Distractors: on the GPU every sub-scene is loaded once, so a distracted env builds each
sub-scene's clutter from its entry when a wave is restored (`distractor_scenes`, see
`roboreel.tasks.distractors`: slot k merged over the sub-scenes, an inert stand-in where a
sub-scene has fewer), and keeps it while the clutter stays the same; a stand-in's state is
`PARKED_STATE` in the stacked restore and is left out of that sub-env's final-state digest.

Keypoints come from ManiSkill's batched poses (`roboreel.demos.synth.keypoints_batch`).
Cameras (`eval.camera_render=on_demand`): all sub-scenes are rendered in one call, at the
steps where the policy is asked for some sub-env or a filmed rollout needs its frame.

Checked on the CPU (tests/test_gpu_parts.py): this class itself on ManiSkill's CPU
simulation with one sub-env (`sim_backend="physx_cpu"`: the serial executor's records, clean
and distracted), the state stacking with stand-ins, the wave's clutter, the per-sub-scene
build (the same physics and pixels as the per-episode build, stand-ins included), the batched
keypoints against the per-env ones on every task, and the rollout loop with B > 1 sub-envs
(`CPUEnvs`). Not run here (no CUDA): the GPU simulation, and so more than one sub-scene.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from omegaconf import DictConfig

from roboreel.assets import DISTRACTOR_POOL
from roboreel.banks.bank import BankEntry
from roboreel.policies.base import ACTION_DIM, EnvSpec
from roboreel.protocol.simenvs import object_poses, progress_of, state_sha256
from roboreel.tasks.distractors import PARKED_STATE, slot_name
from roboreel.tasks.proprio import PROPRIO_DIM, PROPRIO_LAYOUT

# A stand-in's row where an entry has fewer distractors than the slots (a key no entry has is not set):
# as many slots as the pool has kinds bounds any entry's.
_STAND_IN_ROWS = {f"actors/{slot_name(k)}": PARKED_STATE for k in range(len(DISTRACTOR_POOL))}


def stack_states(entries: Sequence[BankEntry], device, fill: dict | None = None) -> dict:
    """The entries' state dicts stacked into one of (B, D) tensors.

    Every entry must hold the same actors, except the keys of `fill` (key -> row): an entry
    without one of those (a sub-scene with fewer distractors) gets its row (the stand-in's).
    """
    fill = fill or {}
    keys = set().union(*(e.state for e in entries))
    for e in entries:
        if keys - set(e.state) - set(fill):
            other = next(o for o in entries if set(o.state) != set(e.state))
            raise ValueError(f"bank entries {other.index} and {e.index} hold different actors; "
                             "they cannot share one batched restore")
    out: dict = {}
    for key in sorted(keys):
        group, name = key.split("/", 1)
        rows = np.stack([e.state[key] if key in e.state else fill[key] for e in entries])
        out.setdefault(group, {})[name] = torch.from_numpy(rows).to(device)
    return out


def wave_clutter(built: list | None, env_idx: Sequence[int], entries: Sequence[BankEntry],
                 num_envs: int) -> list:
    """The sub-scenes' distractor names once these entries are restored into `env_idx` (the scene
    is rebuilt when they differ from `built`'s). A rebuild resets every sub-env, so a partial wave
    that changes the clutter is refused."""
    scenes = [list(n) for n in built] if built is not None else [[] for _ in range(num_envs)]
    for i, e in zip(env_idx, entries, strict=True):
        scenes[int(i)] = list(e.distractor_names)
    if scenes != built and len(env_idx) != num_envs:
        raise ValueError(f"restoring {len(env_idx)} of {num_envs} sub-envs with other distractors than their "
                         "sub-scenes hold: the GPU rebuilds every sub-scene at once, so a wave restores them all")
    return scenes


class GPUEnvs:
    """One ManiSkill env with `num_envs` sub-envs on the GPU simulation.

    Args:
        cfg: the job's config (the env is built as `build_env` builds it).
        cameras: the cameras rendered for the policy.
        num_envs: sub-envs (one per rollout of the run).
        sim_backend: "physx_cuda"; "physx_cpu" with one sub-env runs this class's code on a CPU
            (the tests: the same records as the serial executor's).
    """

    def __init__(self, cfg: DictConfig, cameras: Sequence[str], num_envs: int, sim_backend: str = "physx_cuda"):
        from roboreel.protocol.simenvs import build_env

        self.cameras, self.num_envs, self.sim_backend = tuple(cameras), int(num_envs), sim_backend
        self.env = build_env(cfg, cameras, num_envs=self.num_envs, sim_backend=sim_backend)
        self.u = self.env.unwrapped
        self._obs, self._info = None, {}
        self._final: dict[int, tuple[bool, dict]] = {}
        self._judged: dict[int, dict[str, bool]] = {}  # sub-env -> task -> its success as the rollout ended
        self._held = np.zeros((self.num_envs, ACTION_DIM), dtype=np.float32)  # a masked sub-env holds its last action

    def spec(self, task: str, max_episode_steps: int) -> EnvSpec:
        space = self.env.unwrapped.single_action_space
        w, h = self.u.camera_size
        return EnvSpec(num_envs=self.num_envs, action_low=space.low.copy(), action_high=space.high.copy(),
                       proprio_dim=PROPRIO_DIM, cameras=self.cameras, image_size=(w, h), device=str(self.u.device),
                       control_freq=int(self.u.control_freq), task=task, max_episode_steps=max_episode_steps,
                       robot_uids=str(self.u.robot_uids), objects={k: b.spec for k, b in self.u.task_objects.items()})

    def unwrapped(self, i: int):
        return self.u

    def restore(self, env_idx: Sequence[int], entries: Sequence[BankEntry]) -> None:
        states = stack_states(entries, self.u.device, fill=_STAND_IN_ROWS)
        options = dict(env_idx=torch.as_tensor(list(env_idx), device=self.u.device),
                       reset_to_env_states=dict(env_states=states))
        if self.u.distract:
            # Each sub-scene's clutter, built once for the wave and kept while it holds (also named when it is
            # kept: a one-sub-env CPU env rebuilds at every reset).
            scenes = wave_clutter(self.u.distractor_scenes, env_idx, entries, self.num_envs)
            options.update(reconfigure=scenes != self.u.distractor_scenes, distractor_scenes=scenes)
        self._obs, self._info = self.env.reset(seed=[e.seed for e in entries], options=options)
        for i in env_idx:
            self._judged.pop(int(i), None)

    def qpos_action(self, i: int) -> np.ndarray:
        qpos = self.u.agent.robot.get_qpos()[i, :7].cpu().numpy()
        return np.hstack([qpos, 1.0]).astype(np.float32)

    def observe(self, env_idx: Sequence[int], wants: Sequence[str], prev_actions: np.ndarray) -> dict:
        idx = torch.as_tensor(list(env_idx), device=self.u.device)
        out: dict = {}
        if "proprio" in wants:
            out["proprio"] = self._proprio(idx, prev_actions)
        if "images" in wants and self.cameras:
            sensors = self.sensors()
            out["images"] = {cam: sensors[f"{cam}_camera"]["rgb"][idx].cpu().numpy() for cam in self.cameras}
        if "object_poses" in wants:
            poses = [object_poses(self.u, int(i)) for i in env_idx]
            out["object_poses"] = {k: np.stack([p[k] for p in poses]) for k in poses[0]}
        if "keypoints" in wants:
            from roboreel.demos.synth import keypoints_batch

            out["keypoints"] = keypoints_batch(self.u, env_idx)
        return out

    def views(self, env_idx: Sequence[int]) -> dict[str, np.ndarray]:
        """What a rollout video films, view -> (B, H, W, 3) uint8 (see `CPUEnvs.views`); the render
        camera is rendered once for every sub-scene and indexed."""
        idx = torch.as_tensor(list(env_idx), device=self.u.device)
        if self.cameras:
            sensors = self.sensors()
            return {cam: sensors[f"{cam}_camera"]["rgb"][idx].cpu().numpy() for cam in self.cameras}
        from roboreel.protocol.videos import RENDER_VIEW

        return {RENDER_VIEW: self.u.render_rgb_array()[idx].cpu().numpy()}

    def sensors(self) -> dict:
        """Every sub-scene's sensor data at the current state: rendered in one call at the first read
        since the last step or restore, so only at steps where some sub-env's queue ran dry (or a
        filmed rollout needs its frame)."""
        data = self._obs.get("sensor_data")
        if data is None:
            data = self._obs["sensor_data"] = self.u.capture_sensors()
        return data

    def _proprio(self, idx: torch.Tensor, prev_actions: np.ndarray) -> np.ndarray:
        agent = self.u.agent
        out = np.empty((len(idx), PROPRIO_DIM), dtype=np.float32)
        out[:, PROPRIO_LAYOUT["qpos"]] = agent.robot.get_qpos()[idx].cpu().numpy()
        out[:, PROPRIO_LAYOUT["qvel"]] = agent.robot.get_qvel()[idx].cpu().numpy()
        out[:, PROPRIO_LAYOUT["prev_action"]] = prev_actions
        raw = agent.tcp.pose.raw_pose[idx].cpu().numpy()
        out[:, PROPRIO_LAYOUT["tcp_pos"]], out[:, PROPRIO_LAYOUT["tcp_quat"]] = raw[:, :3], raw[:, 3:7]
        out[:, PROPRIO_LAYOUT["tcp_lin_vel"]] = agent.tcp.linear_velocity[idx].cpu().numpy()
        return out

    def step(self, actions: dict[int, np.ndarray]) -> dict:
        """Step every sub-env (the ones not given hold their last action); results for the given ones."""
        active = list(actions)
        for i, action in actions.items():
            self._held[i] = action
        try:
            self._obs, _, terminated, truncated, self._info = self.env.step(torch.as_tensor(self._held, device=self.u.device))
        except Exception as exc:  # noqa: BLE001  (one simulator for all: every active rollout fails)
            return {i: exc for i in active}
        success = self._info["success"].cpu().numpy()
        term, trunc = terminated.cpu().numpy(), truncated.cpu().numpy()
        out = {i: (bool(success[i]), bool(term[i]), bool(trunc[i])) for i in active}
        for i in active:  # what the record needs is read now: the sub-env keeps stepping after it ends
            self._final[i] = (bool(success[i]), progress_of(self._info, i))
        self._judge([i for i in active if term[i] or trunc[i]])
        return out

    def _judge(self, ending: list[int]) -> None:
        """Every task this scene can judge, on the state of sub-envs `ending`: where a rollout ends
        (terminated or truncated: the loop ends none else but by an error), once for the batch."""
        if not ending:
            return
        judged = {task: self.u.judge(task, self._info).cpu().numpy() for task in self.u.judged_tasks()}
        for i in ending:
            self._judged[i] = {task: bool(v[i]) for task, v in judged.items()}

    def final_success(self, i: int) -> bool:
        return self._final.get(i, (False, {}))[0]

    def progress(self, i: int) -> dict:
        return self._final.get(i, (False, {}))[1]

    def shown_task_success(self, i: int, task: str) -> bool | None:
        """`task`'s success (the run's criterion) on sub-env i's state as its rollout ended (None: not judged here)."""
        return self._judged.get(i, {}).get(task)

    def final_state_sha256(self, i: int) -> str:
        held = len(self.u.distractor_scenes[i]) if self.u.distractor_scenes else 0
        stand_ins = {f"actors/{slot_name(k)}" for k in range(held, len(self.u.distractors))}
        return state_sha256(self.u.get_state_dict(), i, skip=stand_ins)

    def close(self) -> None:
        self.env.close()
