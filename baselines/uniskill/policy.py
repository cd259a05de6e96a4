"""UniSkill at evaluation: skills from the shown demo drive the diffusion policy.

At `reset` the ISD runs once over the demo's front-camera video (and its depth, when the
encoder reads depth): the skill of frame f is that of the window (f, f + k'), k' the
skill gap in the video's frames. Robot step t reads
the skill of the demo frame at the same progress, round(t (N-1) / (T-1)) with N the
video's frames and T the task's mean training trajectory length (clamped at the last
frame): the alignment training uses (`learner.aligned_frame`).

Each decision samples a chunk and answers its `n_action_steps` executed actions, which the
executor's queue executes (LeRobot's `select_action` queues them itself and is called every
step). The policy conditions on the last `n_obs_steps` observations per sub-env (the first
repeated at the start): its `history_steps`, so the executor hands it the steps before each
decision (`observe`) and they are what a policy asked every step would hold. DDIM starts
from noise drawn from the sub-env's own generator (seeded by the episode), so a sub-env's
actions never depend on the others.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import torch

from baselines.uniskill.isd import to_input
from baselines.uniskill.learner import aligned_frame, human_gap
from baselines.uniskill.model import UniSkillNet
from roboreel.policies.base import EnvSpec, Episode
from roboreel.policies.learned import TrainedPolicy, check_visuals, checkpoint_provenance
from roboreel.training.data import resize_depth, resize_images


class UniSkillPolicy(TrainedPolicy):
    """Args:
        checkpoint: a `train.py` checkpoint (``last.pt``); its EMA weights if it has them.
        name, condition: the policy and training condition, to name the train command if missing.
        allow_visual_mismatch: evaluate under other visuals than the training data's.
    """

    uses_demo = True
    observations = ("proprio", "images")

    def __init__(self, checkpoint: str, name: str = "uniskill", condition: str = "ND",
                 allow_visual_mismatch: bool = False):
        self.path, self.allow = str(checkpoint), allow_visual_mismatch
        self.ckpt = self.load_checkpoint(self.path, name, condition)
        a = self.ckpt["model_args"]
        self.cameras, self.prompt_camera, self.gap = tuple(a["cameras"]), a["prompt_camera"], int(a["skill_gap"])
        self.net = UniSkillNet(a["isd"], a["diffusion"], self.cameras, a["image_size"], self.ckpt["stats"],
                               a["fdm_size"])
        self.net.load_state_dict((self.ckpt.get("ema") or {}).get("model") or self.ckpt["model"])
        self.net.eval().requires_grad_(False)
        self.size = (a["image_size"], a["image_size"])
        self.tasks = list(self.ckpt["tasks"])
        self.history_steps = int(self.net.config.n_obs_steps)
        self.mismatch: list[str] = []

    def setup(self, spec: EnvSpec) -> None:
        super().setup(spec)
        self.mismatch = check_visuals(self.ckpt["signature"], spec, self.allow, self.path)
        if spec.task and spec.task not in self.tasks:
            raise ValueError(f"{self.path} was trained on {self.tasks}, not {spec.task}: train it with "
                             f"train.tasks=[...] including {spec.task}")
        self.device = torch.device("cuda" if spec.device.startswith("cuda") else "cpu")
        self.net.to(self.device)
        n = spec.num_envs
        self.skills, self.step = [None] * n, np.zeros(n, np.int64)
        self.frames, self.noise = [None] * n, [None] * n
        self.mean_steps = float(self.net.mean_steps[self.tasks.index(spec.task)] if spec.task else self.net.mean_steps.mean())

    @torch.no_grad()
    def demo_skills(self, demo) -> torch.Tensor:
        """(N, skill_dim): the skill of every frame of the demo's video (zeros with no demo)."""
        if demo is None:
            return torch.zeros(1, self.net.isd.head.out_features, device=self.device)
        frames = demo.frames(self.prompt_camera, range(demo.num_frames), size=self.size)
        nxt = np.minimum(np.arange(len(frames)) + human_gap(self.gap, len(frames), self.mean_steps), len(frames) - 1)
        windows = torch.from_numpy(np.stack([frames, frames[nxt]], axis=1)).to(self.device)
        depth = None
        if self.net.isd.use_depth:
            d = resize_depth(demo.depth(self.prompt_camera, range(demo.num_frames)), self.size)
            depth = torch.from_numpy(np.stack([d, d[nxt]], axis=1)).to(self.device)
        return torch.cat([self.net.skill(to_input(windows[i:i + 64], None if depth is None else depth[i:i + 64]))
                          for i in range(0, len(windows), 64)])

    def reset(self, episodes: list[Episode], env_idx) -> None:
        for ep, i in zip(episodes, env_idx, strict=True):
            i = int(i)
            self.skills[i], self.step[i] = self.demo_skills(ep.demo), 0
            self.frames[i] = deque(maxlen=self.history_steps)
            self.noise[i] = torch.Generator().manual_seed(int(ep.seed))

    def observe(self, obs: dict, env_idx) -> None:
        """Add the observation to each sub-env's history (the first of an episode fills it)."""
        images = {c: resize_images(np.asarray(obs["images"][c]), self.size) for c in self.cameras}
        for b, i in enumerate(env_idx):
            frame = dict(proprio=np.asarray(obs["proprio"][b], np.float32), **{c: images[c][b] for c in self.cameras})
            hist = self.frames[int(i)]
            while len(hist) < hist.maxlen - 1:
                hist.append(frame)
            hist.append(frame)

    @torch.no_grad()
    def plan(self, envs: list[int]) -> np.ndarray:
        """The executed actions (len(envs), n_action_steps, 8) of a chunk sampled for each sub-env of `envs`."""
        hist = [list(self.frames[i]) for i in envs]
        images = {c: torch.from_numpy(np.stack([[h[c] for h in hs] for hs in hist])).to(self.device) for c in self.cameras}
        state = torch.from_numpy(np.stack([[h["proprio"] for h in hs] for hs in hist])).to(self.device)
        skill = torch.stack([self.skills[i][int(aligned_frame(self.step[i], len(self.skills[i]), self.mean_steps))]
                             for i in envs])
        shape = (self.net.config.horizon, 8)
        noise = torch.stack([torch.randn(shape, generator=self.noise[i]) for i in envs]).to(self.device)
        return self.net.sample_actions(self.net.policy_inputs(images, state, skill), noise).cpu().numpy()

    def act(self, obs: dict, env_idx) -> np.ndarray:
        self.observe(obs, env_idx)
        chunks = self.plan([int(i) for i in env_idx]).astype(np.float32)
        self.step[np.asarray(env_idx, dtype=np.int64)] += chunks.shape[1]  # the robot step of the next decision
        return chunks

    def provenance(self) -> dict:
        return checkpoint_provenance(self.ckpt, self.mismatch)
