"""Policies used by the tests to exercise failure handling and demo pairing."""

from __future__ import annotations

import numpy as np

from roboreel.policies.base import Policy, SimplePolicy
from roboreel.policies.oracle import OraclePolicy
from roboreel.policies.reference import ZeroMotionPolicy


class CrashingPolicy(ZeroMotionPolicy):
    """Holds still, but raises inside `act` on the rollouts listed in `crash_on` (while the file
    `crash_while` exists, when given: a server that is down, then up)."""

    def __init__(self, crash_on=(1,), crash_while: str | None = None):
        from pathlib import Path

        self.crash_on = set(crash_on) if crash_while is None or Path(crash_while).exists() else set()

    def reset(self, episode):
        super().reset(episode)
        self._rollout = episode.info["rollout"]

    def act(self, obs):
        if self._rollout in self.crash_on:
            raise RuntimeError("boom: simulated policy crash")
        return super().act(obs)


class UnconfiguredVLMPolicy(CrashingPolicy):
    """Holds still, but on the rollouts in `crash_on` needs a VLM answer nobody can give."""

    def act(self, obs):
        if self._rollout in self.crash_on:
            from roboreel.vlm import VLMNotConfiguredError

            raise VLMNotConfiguredError("no vlm.base_url and no cached answer (a test)")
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


class SuicidalPolicy(ZeroMotionPolicy):
    """Holds still, but kills its own process on the rollouts listed in `die_on` (a worker dying mid-rollout)."""

    def __init__(self, die_on=(1,), once_flag: str | None = None):
        self.die_on, self.once_flag = set(die_on), once_flag

    def reset(self, episode):
        super().reset(episode)
        self._rollout, self._n = episode.info["rollout"], 0

    def act(self, obs):
        self._n += 1
        if self._rollout in self.die_on and self._n == 3:
            import os
            import signal
            from pathlib import Path

            if self.once_flag is None or not Path(self.once_flag).exists():
                if self.once_flag is not None:
                    Path(self.once_flag).touch()
                os.kill(os.getpid(), signal.SIGKILL)
        return super().act(obs)


class HistoryPolicy(Policy):
    """Batched, history-dependent: each sub-env's chunk depends on its demo and every proprio it saw.

    `leak=True` makes a batch-wide history instead (the bug the per-sub-env test must catch).
    """

    observations = ("proprio",)

    def __init__(self, leak: bool = False):
        self.leak, self.log = leak, []

    def setup(self, spec):
        super().setup(spec)
        self.memory = np.zeros((spec.num_envs, 8), dtype=np.float64)
        self.home = np.zeros((spec.num_envs, 8), dtype=np.float32)

    def reset(self, episodes, env_idx):
        for ep, i in zip(episodes, env_idx, strict=True):
            self.memory[i] = float(ep.demo)  # the "demo" is a number in these tests
            self.home[i] = np.zeros(8, np.float32)

    def act(self, obs, env_idx):
        q = obs["proprio"][:, :8].astype(np.float64)
        if self.leak:
            self.memory[env_idx] += q.mean(axis=0)
        else:
            self.memory[env_idx] += q
        chunk = np.repeat(obs["proprio"][:, None, :8], 3, axis=1).copy()
        chunk[:, :, 7] = 1.0
        chunk[:, :, :7] += (1e-3 * np.tanh(self.memory[env_idx, :7]))[:, None].astype(np.float32)
        for b, i in enumerate(env_idx):
            self.log.append((int(i), chunk[b].tobytes()))
        return chunk


class SharedBufferPolicy(Policy):
    """Batched random policy answering sub-env 0 in 3-step chunks and the others in 7-step ones, so
    they ask at different steps; `reuse=True` answers from one output array, written over at each call
    (a pinned transfer buffer, say), which may hold rows another sub-env has not executed yet."""

    observations = ()

    def __init__(self, reuse: bool):
        self.reuse = reuse

    def setup(self, spec):
        super().setup(spec)
        self.buffer, self.rngs = np.zeros((spec.num_envs, 7, 8), np.float32), {}
        self.low, self.high = spec.action_space().low, spec.action_space().high

    def reset(self, episodes, env_idx):
        for ep, i in zip(episodes, env_idx, strict=True):
            self.rngs[int(i)] = np.random.default_rng(ep.seed)

    def act(self, obs, env_idx):
        out = []
        for b, i in enumerate(env_idx):
            t = 3 if i == 0 else 7
            self.buffer[b, :t] = self.rngs[int(i)].uniform(self.low, self.high, size=(t, 8))
            out.append(self.buffer[b, :t] if self.reuse else self.buffer[b, :t].copy())
        return out


class FlakyBatchPolicy(ZeroMotionPolicy):
    """Per-env policy whose chunk for the rollouts in `nan_on` holds a NaN."""

    def __init__(self, nan_on=(1,)):
        self.nan_on = set(nan_on)

    def reset(self, episode):
        super().reset(episode)
        self._bad = episode.info["rollout"] in self.nan_on

    def act(self, obs):
        out = np.array(super().act(obs), dtype=np.float32)
        if self._bad:
            out[3] = np.nan
        return out

    def provenance(self):
        return {"checkpoint_sha256": "0" * 64}


class ShortBatchPolicy(Policy):
    """Batched policy that answers one sub-env too few."""

    observations = ("proprio",)

    def act(self, obs, env_idx):
        q = obs["proprio"][:, :8].copy()
        q[:, 7] = 1.0
        return q[:-1, None, :]


class SlowPolicy(ZeroMotionPolicy):
    """Holds still, slowly (a job that keeps its run file for a while)."""

    def act(self, obs):
        import time

        time.sleep(0.05)
        return super().act(obs)


class PoseReader(ZeroMotionPolicy):
    """Holds still; keeps what it was shown: the env-provided keypoints and object poses, and the episode."""

    observations = ("proprio", "keypoints", "object_poses")

    def reset(self, episode):
        super().reset(episode)
        self.episode, self.seen = episode, []

    def act(self, obs):
        self.seen.append({k: (v.shape if hasattr(v, "shape") else {n: a.shape for n, a in v.items()})
                          for k, v in obs.items()})
        return super().act(obs)


class DemoEchoPolicy(ZeroMotionPolicy):
    """Holds still and says what it was shown: the demo's task and its first frame's mean pixel."""

    uses_demo = True

    def reset(self, episode):
        super().reset(episode)
        frame = episode.demo.frames(episode.demo.cameras[0], [0])
        self._shown = {"demo_task": episode.demo.task, "mean_pixel": float(frame.mean()),
                       "num_frames": int(episode.demo.num_frames)}

    def info(self) -> dict:
        return dict(self._shown)


class RecordingOracle(OraclePolicy):
    """The oracle, saving the chunks it returns in each rollout to ``<record_to>/rollout<i>.npz``."""

    def __init__(self, record_to: str):
        super().__init__()
        self.record_to = record_to

    def reset(self, episode):
        super().reset(episode)
        self.chunks, self._rollout = [], episode.info["rollout"]

    def act(self, obs):
        chunk = super().act(obs)
        self.chunks.append(np.asarray(chunk, np.float32))
        np.savez(f"{self.record_to}/rollout{self._rollout}.npz", *self.chunks)
        return chunk


class PixelChunkPolicy(SimplePolicy):
    """Acts on what its cameras show: each chunk holds the arm's joints plus an offset made from the
    frames' pixels, and its notes carry a digest of every frame it was handed (what the camera
    rendering modes must agree on, frame for frame)."""

    observations = ("proprio", "images")

    def __init__(self, chunk: int = 4, cameras=("front", "hand")):
        self.chunk, self.cameras = int(chunk), tuple(cameras)

    def reset(self, episode):
        import hashlib

        self._seen = hashlib.sha256()

    def act(self, obs):
        offset = np.zeros(8, np.float32)
        for k, cam in enumerate(self.cameras):
            img = np.ascontiguousarray(obs["images"][cam])
            self._seen.update(img.tobytes())
            offset[k::2] += (img.reshape(-1, 3).mean(0)[k % 3] / 255.0 - 0.5) * 0.2
        hold = np.hstack([obs["proprio"][:7], 1.0]).astype(np.float32) + offset
        return np.repeat(hold[None], self.chunk, axis=0) + np.arange(self.chunk, dtype=np.float32)[:, None] * 0.01

    def info(self):
        return {"frames_sha256": self._seen.hexdigest()}


class HistoryChunkPolicy(Policy):
    """Plans 4-step chunks from its last two observations (the front camera's mean and the joints), as
    UniSkill does. `inside=False`: it answers the chunk and reads the step before each decision through
    `history_steps` / `observe`; `inside=True`: it is asked every step and queues the chunk itself (LeRobot's
    `select_action`). Both must execute the same actions."""

    cameras = ("front",)
    observations = ("proprio", "images")

    def __init__(self, inside: bool = False, chunk: int = 4):
        from collections import deque

        self.inside, self.chunk, self.history_steps = bool(inside), int(chunk), 1 if inside else 2
        self._deque = deque

    def setup(self, spec):
        super().setup(spec)
        self.frames = [self._deque(maxlen=2) for _ in range(spec.num_envs)]
        self.queue = [self._deque() for _ in range(spec.num_envs)]

    def reset(self, episodes, env_idx):
        for i in env_idx:
            self.frames[int(i)].clear()
            self.queue[int(i)].clear()

    def observe(self, obs, env_idx):
        for b, i in enumerate(env_idx):
            frame = np.hstack([obs["proprio"][b][:7], obs["images"]["front"][b].mean() / 255.0]).astype(np.float32)
            hist = self.frames[int(i)]
            if not hist:
                hist.append(frame)
            hist.append(frame)

    def _plan(self, i):
        prev, now = self.frames[i]
        hold = np.hstack([now[:7] + 0.5 * (now[:7] - prev[:7]) + 0.1 * (now[7] - prev[7]), 1.0]).astype(np.float32)
        return hold[None] + np.arange(self.chunk, dtype=np.float32)[:, None] * 0.02

    def act(self, obs, env_idx):
        self.observe(obs, env_idx)
        if not self.inside:
            return np.stack([self._plan(int(i)) for i in env_idx])
        for i in env_idx:
            if not self.queue[int(i)]:
                self.queue[int(i)].extend(self._plan(int(i)))
        return np.stack([self.queue[int(i)].popleft()[None] for i in env_idx])
