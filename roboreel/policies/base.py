"""The policy contract: batched by construction, with a per-env adapter for simple policies.

An executor drives every policy the same way, whatever runs the simulation (one CPU env,
a worker process, ManiSkill's GPU simulation with many sub-envs):

1. `setup(spec)` once per run, with the env's `EnvSpec` (sub-env count, action bounds,
   proprio size, cameras and image size, device, control frequency);
2. `reset(episodes, env_idx)` for the sub-envs that start an episode (each `Episode`
   keeps its demo, task info and seed);
3. `act(obs, env_idx) -> (len(env_idx), T, 8)` absolute pd_joint_pos chunks for the
   sub-envs whose action queue ran dry; `obs` holds those sub-envs only, batched
   (`proprio` (B, 36), `images` {cam: (B, H, W, 3)}, `keypoints`, `object_poses`) and only
   what the policy declares in `observations`. The executor owns the chunk queues. Returned
   as a list, an entry may be the exception one sub-env's episode raised: that rollout alone
   is recorded as a `policy_error`.
4. `episode_info(env_idx)` when episodes end: the policy's own notes for the records.

A policy that conditions on an observation history (`history_steps` = h > 1, LeRobot's
`n_obs_steps`) is also handed, by `observe(obs, env_idx)`, the observations of the h - 1
steps before each decision, so its history is what a policy asked every step would hold,
while the cameras are rendered only at those steps.

State is per sub-env: what a policy shows sub-env 0 never depends on sub-env 1.

A policy that acts on one env at a time subclasses `SimplePolicy` (`reset(episode)`,
`act(obs) -> (8,) or (N, 8)`): `as_batched` wraps it in `PerEnvPolicy`, which keeps one
copy per sub-env. Only `privileged` reference policies (the oracle) are handed the env.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any

import numpy as np

OBSERVATIONS = ("proprio", "images", "keypoints", "object_poses")
ACTION_DIM = 8


@dataclass(frozen=True)
class EnvSpec:
    """What a policy may know about the envs it will act in, before the first episode.

    Attributes:
        num_envs: sub-envs stepped together (1 on the CPU executors).
        action_low, action_high: bounds of the 8-d absolute joint action (7 arm + gripper).
        proprio_dim: size of the proprioceptive state (36).
        cameras: cameras rendered for the policy; image_size is (width, height).
        device: where observations live ("cpu" or "cuda").
        control_freq: control steps per second (30).
        task: the task id; max_episode_steps: the horizon.
        robot_uids: the robot's registered id (its visuals: ``..._lowpoly`` or the full meshes).
        objects: the task objects' names and geometry (`roboreel.assets.AssetSpec` by key), the
            same in every episode of the task: a plan's vocabulary and a primitive's sizes.
    """

    num_envs: int
    action_low: np.ndarray
    action_high: np.ndarray
    proprio_dim: int
    cameras: tuple[str, ...]
    image_size: tuple[int, int]
    device: str
    control_freq: int
    task: str = ""
    max_episode_steps: int = 0
    robot_uids: str = ""
    objects: dict = field(default_factory=dict)

    def action_space(self):
        """The gymnasium Box of one sub-env's action."""
        from gymnasium.spaces import Box

        return Box(self.action_low.astype(np.float32), self.action_high.astype(np.float32), dtype=np.float32)


@dataclass
class Episode:
    """What a policy learns about the episode it is about to act in.

    Attributes:
        task: task id.
        description: the task's natural-language description (the expert instruction).
        demo: the demonstration shown for this rollout (`roboreel.demos.Demo`), or None.
        action_space: one sub-env's gymnasium action space.
        seed: a seed for the policy's own randomness (derived from the bank entry).
        env: the unwrapped single env, only for privileged policies (the oracle).
        info: anything else (suite label, run, rollout index, bank entry).
    """

    task: str
    description: str
    demo: Any
    action_space: Any
    seed: int
    env: Any = None
    info: dict = field(default_factory=dict)


class NotAttempted(RuntimeError):
    """Nothing can be attempted: what a policy needs is not there (no VLM endpoint and no cached answer).

    Raised in `reset` or `act` (or returned as a sub-env's chunk), it ends the job instead of
    becoming that rollout's `policy_error`: a record is a result, and a missing endpoint is
    not one (its records would stand, as finished, once the endpoint is configured). In a
    sweep the job's failure is kept and footnoted (`roboreel.protocol.failures`).
    """


def _watches(cls, model) -> bool:
    """Whether a policy built from `model` (its config's `model` node) watches the demo, told
    before it is built (the parent renders missing stand-ins once, for every worker): `uses_demo`.
    A policy whose config decides `uses_demo` overrides this with the same rule."""
    return cls.uses_demo


class Policy:
    """The batched contract (see the module docstring).

    Attributes:
        cameras: the cameras the policy reads (names in `roboreel.tasks.cameras`).
        observations: what it reads, from `OBSERVATIONS`; the env provides only these.
        privileged: whether `Episode.env` is handed over (reference policies only).
        uses_demo: whether the policy conditions on the demonstration video.
        history_steps: observations a decision reads (its own and the history_steps - 1 before it, `observe`).
    """

    cameras: tuple[str, ...] = ()
    observations: tuple[str, ...] = ("proprio",)
    privileged: bool = False
    uses_demo: bool = False
    history_steps: int = 1

    watches = classmethod(_watches)

    @classmethod
    def preflight(cls, model) -> None:
        """Raise what would stop a build from `model` (its config's `model` node), told before
        the run renders demos or builds an env: a missing checkpoint. Nothing by default."""

    def setup(self, spec: EnvSpec) -> None:
        """Once per run, before the first `reset`."""
        self.spec = spec

    def reset(self, episodes: list[Episode], env_idx: np.ndarray) -> None:
        """Start `episodes[i]` in sub-env `env_idx[i]`."""

    def act(self, obs: dict, env_idx: np.ndarray) -> np.ndarray:
        """Chunks (len(env_idx), T, 8) for the sub-envs `env_idx`."""
        raise NotImplementedError

    def observe(self, obs: dict, env_idx: np.ndarray) -> None:
        """An observation of sub-envs `env_idx` between decisions, one of the `history_steps` - 1
        steps before their next `act` (called only for a policy with `history_steps` > 1)."""

    def episode_info(self, env_idx: np.ndarray) -> list[dict]:
        """The policy's notes on the episodes ending in `env_idx` (JSON values), one dict each."""
        return [{} for _ in env_idx]

    def provenance(self) -> dict:
        """What identifies the weights (checkpoint sha256, served model name); empty for none."""
        return {}

    def close(self) -> None:
        """Release resources (servers, processes)."""


class SimplePolicy:
    """One env at a time: `reset(episode)`, then `act(obs)` -> (8,) or a chunk (N, 8).

    `obs` is `{"proprio": (36,), "images": {cam: (H, W, 3)}}` (and whatever else
    `observations` declares) for this policy's env alone. Executors wrap it with `as_batched`.
    """

    cameras: tuple[str, ...] = ()
    observations: tuple[str, ...] = ("proprio",)
    privileged: bool = False
    uses_demo: bool = False

    watches = classmethod(_watches)

    def reset(self, episode: Episode) -> None:
        """Start an episode."""

    def act(self, obs: dict) -> np.ndarray:
        """One action (8,) or a chunk (N, 8)."""
        raise NotImplementedError

    def info(self) -> dict:
        """Notes on the episode that just ended (for the record's policy_info)."""
        return {}

    def provenance(self) -> dict:
        return {}

    def close(self) -> None:
        """Release resources."""


def _chunk(actions) -> np.ndarray:
    """An answer as a (T, 8) chunk; an array stays as it is (the rollout loop makes it float32)."""
    arr = actions if type(actions) is np.ndarray else np.asarray(actions, dtype=np.float32)
    return arr[None] if arr.ndim == 1 else arr


class PerEnvPolicy(Policy):
    """Adapts a `SimplePolicy` to the batched contract: one deep copy per sub-env.

    The copies are made from the pristine object at `setup`, so no state leaks between
    sub-envs. Chunks of different lengths come back as a list of (T_i, 8) arrays, one per
    sub-env (the executors accept both that and one (B, T, 8) array).
    """

    def __init__(self, policy: SimplePolicy):
        self.inner = policy
        self.cameras, self.observations = tuple(policy.cameras), tuple(policy.observations)
        self.privileged, self.uses_demo = policy.privileged, policy.uses_demo
        self.copies: list[SimplePolicy] = []

    def setup(self, spec: EnvSpec) -> None:
        super().setup(spec)
        self.copies = [copy.deepcopy(self.inner) for _ in range(spec.num_envs)]

    def reset(self, episodes, env_idx) -> None:
        for ep, i in zip(episodes, env_idx, strict=True):
            self.copies[int(i)].reset(ep)

    def act(self, obs: dict, env_idx):
        if len(self.copies) == 1:  # one sub-env (the serial and workers executors), as a list: nothing to split
            return [_chunk(self.copies[0].act(_row(obs, 0) if obs else {}))]
        chunks = [_chunk(self.copies[int(i)].act(_row(obs, b))) for b, i in enumerate(env_idx)]
        if len({c.shape for c in chunks}) == 1:
            return np.stack(chunks)
        return chunks

    def episode_info(self, env_idx) -> list[dict]:
        return [self.copies[int(i)].info() for i in env_idx]

    def provenance(self) -> dict:
        return self.inner.provenance()

    def close(self) -> None:
        for p in {id(p): p for p in [self.inner, *self.copies]}.values():
            p.close()


def _row(obs: dict, b: int) -> dict:
    """Sub-env `b`'s slice of a batched observation (nested dicts of arrays)."""
    return {k: _row(v, b) if isinstance(v, dict) else v[b] for k, v in obs.items()}


def as_batched(policy) -> Policy:
    """The batched contract for any built policy (a `SimplePolicy` gets the per-env adapter)."""
    if isinstance(policy, Policy):
        return policy
    if isinstance(policy, SimplePolicy):
        return PerEnvPolicy(policy)
    raise TypeError(f"{type(policy).__name__} is neither a roboreel Policy (batched) nor a SimplePolicy "
                    "(one env); subclass one of roboreel.policies.Policy / SimplePolicy")
