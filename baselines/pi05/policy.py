"""The in-process pi0.5 at evaluation (backend=torch): the batched policy `run.py` drives.

At `reset` each sub-env's prompt (fixed, the task's description, or the VLM's instruction) and,
for the video-conditioned rows, its demo frames are fixed, chosen as training chose them and
read at the training set's size. Each `act` samples a chunk by flow matching (10 Euler steps
from noise drawn from a generator seeded by the episode, so a rollout is reproducible and
sub-envs never share noise) and returns its first `execute_steps` actions.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import torch

from baselines.pi05.inputs import DemoFrames, Prompt, watches
from baselines.pi05.net import Pi05Net
from roboreel.policies.base import EnvSpec, Episode
from roboreel.policies.learned import TrainedPolicy, check_visuals, checkpoint_provenance


def load_net(ckpt: dict) -> Pi05Net:
    """The model a `train.py` checkpoint holds (its EMA weights when it has them), on the CPU."""
    args = ckpt["model_args"]
    net = Pi05Net(tokenizer_json=args["tokenizer_json"], stats=ckpt["stats"], video=args["video"],
                  cameras=args["cameras"], pretrained=args.get("pretrained"), load_weights=False, **args["net"])
    net.load_state_dict((ckpt.get("ema") or {}).get("model") or ckpt["model"])
    return net.eval().requires_grad_(False)


class Pi05Policy(TrainedPolicy):
    """Args:
        checkpoint: a `train.py` checkpoint (``last.pt``).
        name, condition: the policy and training condition, to name the train command if missing.
        prompt: an `inputs.Prompt`; demo: an `inputs.DemoFrames` (None: no video).
        execute_steps: actions of each chunk run before asking again (null: the whole chunk).
        allow_visual_mismatch: evaluate under other visuals than the training data's.
    """

    observations = ("proprio", "images")
    watches = staticmethod(watches)  # the config's rule (inputs.watches), told before it is built

    def __init__(self, checkpoint: str, name: str = "pi05", condition: str = "ND", prompt: Prompt | None = None,
                 demo: DemoFrames | None = None, execute_steps: int | None = None,
                 allow_visual_mismatch: bool = False):
        self.path, self.allow, self.execute_steps = str(checkpoint), allow_visual_mismatch, execute_steps
        self.ckpt = self.load_checkpoint(self.path, name, condition)
        self.net = load_net(self.ckpt)
        args = self.ckpt["model_args"]
        self.cameras, self.prompt = tuple(args["cameras"]), prompt or Prompt()
        size = (int(args["image_size"]),) * 2
        self.demo = replace(demo, size=size) if (demo is not None and self.net.video) else None
        self.uses_demo = self.demo is not None or self.prompt.source == "instruction"
        self.mismatch: list[str] = []

    def setup(self, spec: EnvSpec) -> None:
        super().setup(spec)
        self.mismatch = check_visuals(self.ckpt["signature"], spec, self.allow, self.path)
        self.net.to(torch.device("cuda" if spec.device.startswith("cuda") else "cpu"))
        self.state: list[dict | None] = [None] * spec.num_envs

    def reset(self, episodes: list[Episode], env_idx) -> None:
        for ep, i in zip(episodes, env_idx, strict=True):
            s = {"prompt": self.prompt(ep), "noise": torch.Generator().manual_seed(int(ep.seed))}
            if self.demo is not None:
                s["frames"], s["ids"] = self.demo(ep.demo, ep.seed)
            self.state[int(i)] = s

    def act(self, obs: dict, env_idx) -> np.ndarray:
        rows = [self.state[int(i)] for i in env_idx]
        flow = self.net.flow.config
        noise = torch.stack([torch.randn(flow.n_action_steps, flow.max_action_dim, generator=s["noise"])
                             for s in rows]).to(self.net.device_())
        demo = (np.stack([s["frames"] for s in rows]), np.stack([s["ids"] for s in rows])) if self.demo else None
        images = {c: np.asarray(obs["images"][c]) for c in self.cameras}
        chunk = self.net.act(images, np.asarray(obs["proprio"]), [s["prompt"] for s in rows], demo, noise)
        return chunk[:, : self.execute_steps] if self.execute_steps else chunk

    def provenance(self) -> dict:
        return checkpoint_provenance(self.ckpt, self.mismatch)
