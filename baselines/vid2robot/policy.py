"""Vid2Robot at evaluation: the batched policy that `run.py` drives.

At `reset` the shown demo's front-camera video gives P prompt frames (one at the centre
of each of P equal segments: training drew one uniformly inside each) and their latents
are computed once. Each `act` appends the sub-envs' current camera frames to their
histories (the first frame repeated until S are seen, as training clamps at step 0) and
returns the decoded chunk of C absolute joint actions, executed open loop. So the history
holds one frame per executed chunk (steps t, t-C, ...), which is how training samples it
(`state_stride` = C): consecutive frames there would show the policy another motion.
`execute=k` (a divisor of C) returns only the chunk's first k actions, so the policy looks again
every k steps; its history still shows steps t, t-C, ... (every C/k-th frame it has seen).
"""

from __future__ import annotations

from collections import deque

import numpy as np
import torch

from baselines.vid2robot.learner import build_net
from roboreel.policies.base import EnvSpec, Episode
from roboreel.policies.learned import TrainedPolicy, check_visuals, checkpoint_provenance
from roboreel.training.data import prompt_indices, resize_images


class Vid2RobotPolicy(TrainedPolicy):
    """Args:
        checkpoint: a `train.py` checkpoint (``last.pt``); its EMA weights if it has them.
        name, condition: the policy and training condition, to name the train command if missing.
        allow_visual_mismatch: evaluate under other visuals than the training data's.
        blank_cameras: feed black robot-camera frames (the check that the cameras are used).
        decoding: argmax (the paper) or expectation over the arm joints' bins (`Vid2RobotNet.decode`).
        execute: actions of each chunk executed before the next look (null: the whole chunk, the paper).
    """

    uses_demo = True
    observations = ("proprio", "images")

    def __init__(self, checkpoint: str, name: str = "vid2robot", condition: str = "ND",
                 allow_visual_mismatch: bool = False, blank_cameras: bool = False, decoding: str = "argmax",
                 execute: int | None = None):
        self.path, self.allow, self.blank = str(checkpoint), allow_visual_mismatch, blank_cameras
        self.decoding = decoding
        self.ckpt = self.load_checkpoint(self.path, name, condition)
        args = self.ckpt["model_args"]
        self.cameras, self.prompt_camera = tuple(args["cameras"]), args["prompt_camera"]
        self.net = build_net(args["net"], self.cameras, self.ckpt["tasks"], self.ckpt["stats"])
        weights = (self.ckpt.get("ema") or {}).get("model") or self.ckpt["model"]
        self.net.load_state_dict(weights)
        self.net.eval().requires_grad_(False)
        self.size = tuple(self.net.vit.vit.image_size for _ in range(2))
        self.mismatch: list[str] = []
        chunk = self.net.chunk
        self.execute = chunk if execute is None else int(execute)
        if not 1 <= self.execute <= chunk or chunk % self.execute:
            raise ValueError(f"policy.model.execute={execute}: must divide the chunk of {chunk} actions "
                             f"(one of {[k for k in range(1, chunk + 1) if chunk % k == 0]}), or null for all of it")
        # Frames seen per chunk: the history keeps enough of them to show steps t, t-C, ... .
        self.every = chunk // self.execute

    def setup(self, spec: EnvSpec) -> None:
        super().setup(spec)
        self.mismatch = check_visuals(self.ckpt["signature"], spec, self.allow, self.path)
        self.device = torch.device("cuda" if spec.device.startswith("cuda") else "cpu")
        self.net.to(self.device)
        self.prompts: list = [None] * spec.num_envs
        self.history: list = [None] * spec.num_envs

    @torch.no_grad()
    def reset(self, episodes: list[Episode], env_idx) -> None:
        p = self.net.prompt_frames
        frames = []
        for ep in episodes:
            if ep.demo is None:
                frames.append(np.zeros((p, *self.size, 3), np.uint8))
            else:
                frames.append(ep.demo.frames(self.prompt_camera, prompt_indices(ep.demo.num_frames, p), size=self.size))
        latents, _ = self.net.encode_prompt(torch.from_numpy(np.stack(frames)).to(self.device))
        for b, i in enumerate(env_idx):
            self.prompts[int(i)] = latents[b : b + 1]
            self.history[int(i)] = {c: deque(maxlen=(self.net.state_frames - 1) * self.every + 1)
                                    for c in self.cameras}

    @torch.no_grad()
    def act(self, obs: dict, env_idx) -> np.ndarray:
        for cam in self.cameras:
            images = resize_images(np.asarray(obs["images"][cam]), self.size)
            if self.blank:
                images = np.zeros_like(images)
            for b, i in enumerate(env_idx):
                hist = self.history[int(i)][cam]
                while len(hist) < hist.maxlen - 1:
                    hist.append(images[b])
                hist.append(images[b])
        state = [torch.from_numpy(np.stack([self._state_frames(int(i), c) for i in env_idx])).to(self.device)
                 for c in self.cameras]
        state_lat, _ = self.net.encode_state(state)
        prompt_lat = torch.cat([self.prompts[int(i)] for i in env_idx])
        proprio = torch.as_tensor(np.asarray(obs["proprio"]), device=self.device)
        logits = self.net.action_logits(prompt_lat, state_lat, self.net.normalise_proprio(proprio))
        chunk = self.net.decode(logits, proprio, self.decoding)[:, : self.execute]
        return chunk.cpu().numpy().astype(np.float32)

    def _state_frames(self, i: int, cam: str) -> np.ndarray:
        """The S frames one chunk apart (steps t - (S-1)C, ..., t), oldest first."""
        seen = list(self.history[i][cam])
        return np.stack(seen[::-1][:: self.every][::-1])

    def episode_info(self, env_idx) -> list[dict]:
        info = {"blank_cameras": True} if self.blank else {}
        if self.decoding != "argmax":
            info["decoding"] = self.decoding
        if self.execute != self.net.chunk:
            info["execute"] = self.execute
        return [dict(info) for _ in env_idx]

    def provenance(self) -> dict:
        return checkpoint_provenance(self.ckpt, self.mismatch)
