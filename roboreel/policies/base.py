"""The one interface every policy implements, and what it is handed.

A rollout calls `reset(episode)` once (with the episode's demonstration and task info),
then `act(obs)` until the episode ends. `act` returns one 8-d absolute pd_joint_pos
action or a chunk (N, 8) that the rollout executes in order before asking again. A
policy declares the cameras it needs, so the env renders only those (none: no
rendering at all), and whether it is privileged (the oracle: it is handed the env).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class Episode:
    """What a policy learns about the episode it is about to act in.

    Attributes:
        task: task id.
        description: the task's natural-language description (the expert instruction).
        demo: the demonstration shown for this rollout (`roboreel.demos.Demo`), or None.
        action_space: the env's gymnasium action space.
        seed: a seed for the policy's own randomness (derived from the bank entry).
        env: the unwrapped env, only for privileged policies (the oracle).
        info: anything else (suite label, run, rollout index).
    """

    task: str
    description: str
    demo: Any
    action_space: Any
    seed: int
    env: Any = None
    info: dict = field(default_factory=dict)


class Policy:
    """Base class: a policy acts on observations `{"proprio": (36,), "images": {cam: HxWx3}}`.

    Attributes:
        cameras: the cameras the policy reads (names in `roboreel.tasks.cameras`).
        privileged: whether `Episode.env` is handed over (reference policies only).
        uses_demo: whether the policy conditions on the demonstration video.
    """

    cameras: tuple[str, ...] = ()
    privileged: bool = False
    uses_demo: bool = False

    def reset(self, episode: Episode) -> None:
        """Start an episode."""

    def act(self, obs: dict) -> np.ndarray:
        """One action (8,) or a chunk (N, 8)."""
        raise NotImplementedError

    def close(self) -> None:
        """Release resources (servers, processes)."""
