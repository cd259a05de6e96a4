"""Any LeRobot policy `lerobot-train` wrote, evaluated as a row: ``policy=lerobot policy.pretrained=<folder>``.

LeRobot's factory builds the class its ``config.json`` names (ACT, Diffusion, ...) and loads its
weights and normalisation from ``model.safetensors``, in eval mode, on CUDA where there is one.
Its inputs are mapped from RoboReel's observation: ``observation.images.<cam>`` from the env camera
of that name (float in [0, 1], channels first), ``observation.state`` the 36-d proprio in
`PROPRIO_LAYOUT` order, and ``task`` the task's description for a policy that reads language;
the env renders the cameras at the size of the export it was trained on (`checkpoint.export_meta`).

It answers chunks: one call gives its ``n_action_steps`` actions (`predict_action_chunk`), which
the executor's queue runs, batched over the sub-envs. A policy that reads an observation history
(Diffusion's ``n_obs_steps``) keeps one per sub-env, filled as LeRobot fills its own (the first
observation repeated), and is handed the steps before each decision (`Policy.history_steps`).
It reads no demonstration: under ``eval.demo=shuffled`` its row is expected to get the ¶.
"""

from __future__ import annotations

import importlib.metadata
from collections import deque
from contextlib import contextmanager

import numpy as np
import torch

from baselines.lerobot import checkpoint as ck
from roboreel.collect.lerobot_compat import _from_lerobot
from roboreel.policies.base import EnvSpec, Policy
from roboreel.policies.learned import check_visuals
from roboreel.training.checkpoint import file_sha256

OBS_IMAGES = "observation.images"


@contextmanager
def _one_thread(device: str):
    """CPU inference on one thread, as in a worker process (`eval.executor=workers`): a convolution's
    float result depends on how many threads split it, and the executor must never change a record."""
    if device != "cpu":
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def _device(device: str) -> str:
    return ("cuda" if torch.cuda.is_available() else "cpu") if device == "auto" else device


class LeRobotPolicy(Policy):
    """Args:
        pretrained: lerobot-train's ``.../checkpoints/<step>/pretrained_model`` folder.
        dataset_meta: the export it was trained on (its root or ``meta/roboreel.json``); None: found
            through the checkpoint's ``train_config.json``.
        device: ``auto`` (CUDA where there is one), ``cpu`` or ``cuda``.
        allow_visual_mismatch: evaluate under other visuals than the export's (the records say so).
        name: the row's name, for the records.
    """

    observations = ("proprio", "images")

    @classmethod
    def preflight(cls, model) -> None:
        folder = ck.checkpoint_folder(model.get("pretrained"))
        ck.cameras_read(ck.read_config(folder))
        ck.export_meta(folder, model.get("dataset_meta"))

    @classmethod
    def visual_signature(cls, model) -> dict:
        """What the run renders, read before the env is built (`roboreel.protocol.visuals`)."""
        try:
            folder = ck.checkpoint_folder(model.get("pretrained"))
            return ck.visual_signature(ck.export_meta(folder, model.get("dataset_meta")))
        except (ck.LeRobotCheckpointError, OSError, ValueError):
            return {}  # the preflight names what is wrong

    def __init__(self, pretrained: str | None = None, dataset_meta: str | None = None, device: str = "auto",
                 allow_visual_mismatch: bool = False, name: str = "lerobot"):
        self.folder = ck.checkpoint_folder(pretrained)
        config = ck.read_config(self.folder)
        self.cameras = ck.cameras_read(config)
        self.signature = ck.visual_signature(ck.export_meta(self.folder, dataset_meta))
        self.allow, self.name, self.device = allow_visual_mismatch, name, _device(device)
        self.kind = ck.policy_type(self.folder)
        self.model = self._load(self.kind)
        self.history_steps = int(getattr(self.model.config, "n_obs_steps", 1) or 1)
        self.n_action_steps = int(getattr(self.model.config, "n_action_steps", 1) or 1)
        self.mismatch: list[str] = []
        if self.history_steps > 1:  # resolved once: observe runs it every step before a decision
            self._populate_queues, = _from_lerobot("lerobot.policies.utils", ("populate_queues",), "policy=lerobot")

    def _load(self, kind: str):
        get_policy_class, = _from_lerobot("lerobot.policies.factory", ("get_policy_class",), "policy=lerobot")
        PreTrainedConfig, = _from_lerobot("lerobot.configs.policies", ("PreTrainedConfig",), "policy=lerobot")
        try:
            cls = get_policy_class(kind)
        except NotImplementedError:
            raise ck.LeRobotCheckpointError(
                f"{self.folder}: LeRobot {importlib.metadata.version('lerobot')} cannot build a policy of type "
                f"{kind!r} (it builds act, diffusion, pi0, pi0fast, smolvla, tdmpc, vqbet, sac)") from None
        config = PreTrainedConfig.from_pretrained(str(self.folder))
        config.device = self.device
        try:
            policy = cls.from_pretrained(str(self.folder), config=config)
        except OSError as err:  # a backbone's config or tokenizer the offline cache lacks
            raise ck.hub_parts_error(self.folder, ck.read_config(self.folder), err) from err
        return policy.to(self.device).eval()

    def setup(self, spec: EnvSpec) -> None:
        super().setup(spec)
        self.mismatch = check_visuals(self.signature, spec, self.allow, self.folder)
        self.tasks: list[str] = [""] * spec.num_envs
        self.seeds, self.calls = [0] * spec.num_envs, [0] * spec.num_envs
        self.queues: list[dict[str, deque] | None] = [None] * spec.num_envs

    def reset(self, episodes, env_idx) -> None:
        for ep, i in zip(episodes, env_idx, strict=True):
            self.tasks[int(i)], self.queues[int(i)] = ep.description, None
            self.seeds[int(i)], self.calls[int(i)] = int(ep.seed), 0

    def _batch(self, obs: dict, env_idx) -> dict:
        batch = {"observation.state": torch.as_tensor(np.asarray(obs["proprio"]), dtype=torch.float32)}
        for cam in self.cameras:
            images = torch.as_tensor(np.asarray(obs["images"][cam]))
            batch[f"{ck.IMAGE_PREFIX}{cam}"] = images.permute(0, 3, 1, 2).float().div_(255.0)
        batch = {k: v.to(self.device) for k, v in batch.items()}
        batch["task"] = [self.tasks[int(i)] for i in env_idx]
        return batch

    def _remember(self, batch: dict, env_idx) -> None:
        """Each sub-env's normalised observation into its own history (LeRobot's `populate_queues`)."""
        model = self.model
        normed = dict(model.normalize_inputs({k: v for k, v in batch.items() if k != "task"}))
        if model.config.image_features:
            normed[OBS_IMAGES] = torch.stack([normed[k] for k in model.config.image_features], dim=-4)
        for b, i in enumerate(env_idx):
            if self.queues[int(i)] is None:
                self.queues[int(i)] = {k: deque(maxlen=self.history_steps) for k in normed}
            self._populate_queues(self.queues[int(i)], {k: v[b : b + 1] for k, v in normed.items()})

    def observe(self, obs: dict, env_idx) -> None:
        self._remember(self._batch(obs, env_idx), env_idx)

    @torch.no_grad()
    def act(self, obs: dict, env_idx) -> np.ndarray:
        with _one_thread(self.device):
            batch = self._batch(obs, env_idx)
            if self.history_steps > 1:  # Diffusion: its own predict_action_chunk reads the policy's one queue
                self._remember(batch, env_idx)
                torch.manual_seed(self._noise_seed(env_idx))  # its sampling noise: the rollout's, not the process's
                keys = [k for k in self.queues[int(env_idx[0])] if k in self.model.config.input_features or k == OBS_IMAGES]
                stacked = {k: torch.cat([torch.stack(list(self.queues[int(i)][k]), dim=1) for i in env_idx]) for k in keys}
                actions = self.model.diffusion.generate_actions(stacked)
                actions = self.model.unnormalize_outputs({"action": actions})["action"]
            else:
                actions = self.model.predict_action_chunk(batch)
        return actions[:, : self.n_action_steps].float().cpu().numpy()

    def _noise_seed(self, env_idx) -> int:
        """A seed from the episodes' seeds and how many chunks each has asked for: the same rollout draws
        the same noise in any executor that asks for it alone (serial, workers)."""
        key = []
        for i in env_idx:
            self.calls[int(i)] += 1
            key += [self.seeds[int(i)], self.calls[int(i)]]
        return int(np.random.SeedSequence(key).generate_state(1)[0])

    def provenance(self) -> dict:
        out = dict(checkpoint_sha256=file_sha256(self.folder / ck.WEIGHTS), lerobot=importlib.metadata.version("lerobot"),
                   lerobot_type=self.kind, policy_class=type(self.model).__name__,
                   preset="external", weights=str(self.folder))
        if self.mismatch:
            out["visual_mismatch"] = "; ".join(self.mismatch)
        return out
