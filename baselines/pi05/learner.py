"""Training the in-process pi0.5 (the `policy.learner` of the pi0.5 family, backend=torch).

A sample is robot step t of a training trajectory: the front and wrist frames and the joint
state at t, the actions t .. t+H-1 (past the end, the last one repeated and masked out of the
loss, as LeRobot's `action_is_pad`), and the prompt. The video-conditioned rows pair it with a
random training video of the same task, shown as the evaluation shows one (`inputs.DemoFrames`:
uniform, or around that video's keyframes); the language rows take the task's description or
the VLM's instruction for that video (`inputs.Prompt`, through the VLM cache).

Optimisation (the paper's video-conditioned pi0.5): AdamW betas (0.9, 0.95), eps 1e-8, weight
decay 1e-10, gradients clipped at 1.0 (`train.grad_clip`), cosine from `lr` after `warmup_steps`
down to `lr` x `final_lr_ratio`, EMA 0.999.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import torch

from baselines.pi05.inputs import DemoFrames, Prompt
from baselines.pi05.net import Pi05Net
from baselines.pi05.tokenizer import build_word_tokenizer
from roboreel.collect.lerobot_export import task_description
from roboreel.training.schedules import warmup_cosine


class Pi05Learner:
    """What `roboreel.training.loop` needs (see its learner contract).

    Args:
        net: `Pi05Net` arguments (size, chunk, num_steps, grid, pos_dim, max_tokens, ...).
        prompt: an `inputs.Prompt` (fixed, description or instruction).
        demo: an `inputs.DemoFrames`, or None for the language-conditioned rows.
        cameras: the robot cameras; image_size: their size in the training set.
        lr, warmup_steps, final_lr_ratio, weight_decay: the optimiser and schedule.
        pretrained: a local folder: PaliGemma's tokenizer and LeRobot's pi0.5 ``model.safetensors`` or openpi's ``params/``.
        cache_features: keep the frozen tower's demo-frame features (`DemoFeatureCache`).
    """

    prompt_camera = "front"
    ema_decay = 0.999

    def __init__(self, net: dict, prompt: Prompt | None = None, demo: DemoFrames | None = None,
                 cameras=("front", "hand"), image_size: int = 224, lr: float = 5e-5, warmup_steps: int = 1000,
                 final_lr_ratio: float = 0.1, weight_decay: float = 1e-10, pretrained: str | None = None,
                 cache_features: bool = True):
        self.net_args, self.prompt, self.demo = dict(net), prompt or Prompt(), demo
        self.cameras, self.image_size = tuple(cameras), (int(image_size), int(image_size))
        self.lr, self.warmup, self.final, self.wd = lr, int(warmup_steps), final_lr_ratio, weight_decay
        self.pretrained, self.cache_features = pretrained, cache_features
        self.weights_note = "random init (no pi05_base weights given)"
        self.tokenizer_json = None
        self._prompts: dict = {}
        self.features = DemoFeatureCache()

    def model_args(self) -> dict:
        return dict(net=self.net_args, cameras=list(self.cameras), image_size=self.image_size[0],
                    tokenizer_json=self.tokenizer_json, video=self.demo is not None,
                    prompt_camera=self.prompt_camera, pretrained=self.pretrained)

    def build_model(self, stats: dict, tasks: list[str]) -> Pi05Net:
        texts = [self.prompt.text, *(task_description(t) for t in tasks)]
        self.tokenizer_json = build_word_tokenizer(texts)
        net = Pi05Net(tokenizer_json=self.tokenizer_json, stats=stats, video=self.demo is not None,
                      cameras=self.cameras, pretrained=self.pretrained, **self.net_args)
        self.weights_note = net.weights_note
        return net

    def batch(self, data, rng: np.random.Generator, batch_size: int) -> dict:
        chunk = int(self.net_args.get("chunk", 50))
        images = {c: [] for c in self.cameras}
        proprio, actions, pad, prompts, frames, ids, keys = [], [], [], [], [], [], []
        for k, j, t in data.draw(rng, batch_size):
            d = data.data[k]
            ep = d.episodes[j]
            for c in self.cameras:
                images[c].append(ep.frames[c][t])
            proprio.append(ep.proprio[t])
            steps = np.arange(t, t + chunk)
            actions.append(ep.actions[np.clip(steps, None, ep.steps - 1)])
            pad.append(steps >= ep.steps)
            demo_id = list(d.prompts)[rng.integers(0, len(d.prompts))]
            demo = d.prompt_demos[demo_id]
            prompts.append(self.prompt_of(d.task, demo))
            if self.demo is not None:
                idx = self.demo.indices(demo, int(rng.integers(0, 2**31)))
                frames.append(d.prompts[demo_id][idx])
                ids.append(idx)
                keys.append((int(k), int(demo_id)))
        out = dict(images={c: np.stack(v) for c, v in images.items()}, proprio=np.stack(proprio),
                   actions=np.stack(actions), pad=np.stack(pad), prompts=prompts)
        out["demo"] = (np.stack(frames), np.stack(ids)) if frames else None
        out["demo_keys"] = np.asarray(keys, np.int64) if keys else None
        return out

    def prompt_of(self, task: str, demo) -> str:
        """The prompt a training video gives (the VLM's answer read once a run, not once a step)."""
        key = (task, demo.demo_id)
        if key not in self._prompts:
            self._prompts[key] = self.prompt(SimpleNamespace(description=task_description(task), demo=demo))
        return self._prompts[key]

    def optimizer(self, model: Pi05Net, steps: int):
        opt = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad], lr=self.lr,
                                betas=(0.9, 0.95), eps=1e-8, weight_decay=self.wd)
        factor = warmup_cosine(max(1, self.warmup), steps, 1.0, self.final)  # a factor of 1 down to `final`
        return opt, torch.optim.lr_scheduler.LambdaLR(opt, factor)

    def loss(self, model: Pi05Net, batch: dict) -> tuple[torch.Tensor, dict]:
        features = None
        if batch["demo"] is not None and self.cache_features and model.tower_frozen:
            features = self.features.get(model, batch["demo"], batch["demo_keys"])
        loss = model.loss(batch["images"], batch["proprio"], batch["prompts"], batch["actions"], batch["pad"],
                          batch["demo"], features)
        return loss, {}


class DemoFeatureCache:
    """The frozen tower's pooled features of training-video frames, computed once a frame.

    The paper precomputes them before training; here each frame is computed the first time a
    batch draws it and kept (float16, on the CPU): 32 KB a frame at the paper's width, so the
    uniform rows' 32 frames of 80 videos x 10 tasks hold 0.8 GB. Valid only while the tower is
    frozen (`Pi05Net.tower_frozen`), which the learner checks.
    """

    def __init__(self, chunk: int = 256):
        self.store: dict[tuple[int, int, int], torch.Tensor] = {}
        self.chunk = chunk

    def get(self, model: Pi05Net, demo, keys: np.ndarray) -> torch.Tensor:
        frames, ids = demo
        want = [(int(k), int(v), int(f)) for (k, v), row in zip(keys, ids, strict=True) for f in row]
        missing = {w: (b, j) for b, (k, v) in enumerate(keys) for j, f in enumerate(ids[b])
                   if (w := (int(k), int(v), int(f))) not in self.store}
        todo = list(missing.items())
        for start in range(0, len(todo), self.chunk):  # bounded tower batches on the first steps
            part = todo[start : start + self.chunk]
            with torch.no_grad():
                computed = model.frame_features(np.stack([frames[b, j] for _, (b, j) in part]))
            for (key, _), value in zip(part, computed, strict=True):
                self.store[key] = value.to("cpu", torch.float16)
        b, t = ids.shape
        return torch.stack([self.store[w] for w in want]).float().reshape(b, t, *self.store[want[0]].shape)
