"""Reference policies: lower bounds and plumbing checks."""

from __future__ import annotations

import numpy as np

from roboreel.policies.base import Episode, SimplePolicy
from roboreel.tasks.proprio import PROPRIO_LAYOUT


class RandomPolicy(SimplePolicy):
    """Uniformly random absolute joint targets within the action space (seeded per episode)."""

    observations = ()  # blind: no observation is assembled for it

    def __init__(self, chunk: int = 1, cameras=()):
        # cameras: rendered but unread, so a benchmark can price a vision policy's simulation
        self.chunk, self.cameras = chunk, tuple(cameras)
        self.observations = ("images",) if self.cameras else ()
        self._rng = np.random.default_rng(0)
        self._low = self._high = None

    def reset(self, episode: Episode) -> None:
        self._rng = np.random.default_rng(episode.seed)
        self._low, self._high = episode.action_space.low, episode.action_space.high
        self._size = (self.chunk, len(self._low))

    def act(self, obs: dict) -> np.ndarray:
        return self._rng.uniform(self._low, self._high, size=self._size).astype(np.float32)


class ZeroMotionPolicy(SimplePolicy):
    """The zero action of an absolute joint controller: hold the start pose, gripper open."""

    def reset(self, episode: Episode) -> None:
        self._hold = None

    def act(self, obs: dict) -> np.ndarray:
        if self._hold is None:
            self._hold = np.hstack([obs["proprio"][PROPRIO_LAYOUT["qpos"]][:7], 1.0]).astype(np.float32)
        return self._hold
