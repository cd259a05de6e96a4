"""Policies used by the tests to exercise failure handling and demo pairing."""

from __future__ import annotations

import numpy as np

from roboreel.policies.reference import ZeroMotionPolicy


class CrashingPolicy(ZeroMotionPolicy):
    """Holds still, but raises inside `act` on the rollouts listed in `crash_on`."""

    def __init__(self, crash_on=(1,)):
        self.crash_on = set(crash_on)

    def reset(self, episode):
        super().reset(episode)
        self._rollout = episode.info["rollout"]

    def act(self, obs):
        if self._rollout in self.crash_on:
            raise RuntimeError("boom: simulated policy crash")
        return super().act(obs)


class BadShapePolicy(ZeroMotionPolicy):
    """Returns 7-d actions (the gripper forgotten)."""

    def act(self, obs):
        return np.zeros(7, dtype=np.float32)


class DemoWatchingPolicy(ZeroMotionPolicy):
    """Holds still, but conditions on the demo: it must be handed one it can decode."""

    uses_demo = True

    def reset(self, episode):
        assert episode.demo is not None, "a demo-conditioned policy got no demo"
        self.first_frame = episode.demo.frames(episode.demo.cameras[0], [0])
        super().reset(episode)
