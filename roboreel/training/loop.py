"""The one training loop every learned baseline uses (`python train.py policy=... suite=...`).

A baseline brings a *learner* (`policy.learner`, built with `_target_`; its contract is
`roboreel.training.learner.Learner`), which knows its model and losses; this loop owns
everything else: the training set, seeding, the optimiser step, EMA, logging, and
checkpoints that make a killed run resumable to the same losses (see
`roboreel.training.checkpoint`).
"""

from __future__ import annotations

import logging
import shutil
import time
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from roboreel.training.checkpoint import LAST, load, rng_state, save_atomic, set_rng_state
from roboreel.training.data import TrainingSet
from roboreel.training.loggers import METRICS, plot_loss

log = logging.getLogger("roboreel.train")
# Keys that may change between a run and its resumption without changing what is trained.
RESUMABLE_KEYS = ("steps", "checkpoint_every", "log_every", "threads", "overwrite", "out_dir", "device")


class NotTrainableError(ValueError):
    """train.py was given a policy with no learner (a reference or plan-based policy)."""


class EMA:
    """Exponential moving average of a model's weights, with the warm-up of diffusers'
    EMAModel: decay = 1 - (1 + step) ** -power, capped at `max_decay`; with no `power`, a
    constant `max_decay` (openpi's EMA)."""

    def __init__(self, model: torch.nn.Module, power: float | None = 0.75, max_decay: float = 0.9999):
        import copy

        self.model = copy.deepcopy(model).eval().requires_grad_(False)
        self.power, self.max_decay, self.step = power, max_decay, 0

    @torch.no_grad()
    def update(self, model: torch.nn.Module) -> None:
        self.step += 1
        decay = self.max_decay if self.power is None else min(self.max_decay, 1 - (1 + self.step) ** -self.power)
        for e, p in zip(self.model.parameters(), model.parameters(), strict=True):
            e.lerp_(p.detach(), 1 - decay)
        for e, b in zip(self.model.buffers(), model.buffers(), strict=True):
            e.copy_(b)

    def state_dict(self) -> dict:
        return dict(model=self.model.state_dict(), step=self.step)

    def load_state_dict(self, state: dict) -> None:
        self.model.load_state_dict(state["model"])
        self.step = state["step"]


def train_device(name: str) -> torch.device:
    """`train.device`: auto is CUDA when there is one; asking for CUDA without one is an error."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"train.device={name}, but torch sees no CUDA device here; use train.device=cpu")
    try:
        return torch.device(name)
    except RuntimeError as exc:
        raise ValueError(f"train.device={name} is no torch device ({exc}); use auto, cpu, cuda or cuda:N") from None


def tasks_of(cfg: DictConfig) -> list[str]:
    from roboreel.tasks import TASKS

    tasks = list(cfg.train.tasks) if cfg.train.tasks else TASKS.names()
    for t in tasks:
        TASKS.get(t)  # an unknown task fails here, naming the known ones
    return tasks


def comparable(config: dict) -> dict:
    """The part of a resolved config that must match for a run to resume another."""
    from roboreel.protocol.identity import drop_dotted, without_endpoints

    train = {k: v for k, v in config["train"].items() if k not in RESUMABLE_KEYS}
    out = dict(policy=without_endpoints(config["policy"]), train=train, suite=config["suite"]["train_condition"])
    # policy.checkpoint (and policy.model.checkpoint, its copy) is where evaluation finds this
    # run, train.out_dir's twin: a run folder moved to another checkpoints_dir is the same run.
    for dotted in ("policy.checkpoint", "policy.model.checkpoint"):
        drop_dotted(out, dotted)
    return out


class Trainer:
    """One training run: `run()` trains to `train.steps`, resuming from ``last.pt`` if present."""

    def __init__(self, cfg: DictConfig):
        from roboreel.config import build

        self.cfg, self.out = cfg, Path(cfg.train.out_dir).expanduser()
        if cfg.train.threads:
            torch.set_num_threads(int(cfg.train.threads))
        self.config = OmegaConf.to_container(cfg, resolve=True)
        if cfg.policy.get("learner") is None:
            from roboreel.sweeps import trainable_policies

            raise NotTrainableError(f"policy={cfg.policy.name} has no learner (policy.learner is null): it is not trained. "
                                    f"Policies train.py trains: {', '.join(trainable_policies())}")
        pretrained = cfg.policy.get("pretrained")
        if pretrained and not Path(str(pretrained)).expanduser().exists():  # found before minutes of data loading
            raise FileNotFoundError(f"policy.pretrained={pretrained}: no such file or folder (the local weights to start "
                                    "from; policy.pretrained=null starts from random weights, and the records say so)")
        self.learner = build(cfg.policy.learner)
        self.tasks = tasks_of(cfg)
        self.device = train_device(cfg.train.device)  # a bad device fails before the data is read
        self.data = self.load_data(cfg)
        if getattr(self.learner, "per_task", False):  # one model per task: <out_dir>/<task>/last.pt
            self.out = self.out / self.tasks[0]
        log.info("training set %s: %s (fingerprint %s)", cfg.suite.train_condition, self.data.summary(),
                 self.data.fingerprint[:12])
        torch.manual_seed(cfg.train.seed)
        self.rng = np.random.default_rng(cfg.train.seed)
        self.model = self.learner.build_model(self.data.stats, self.tasks).to(self.device)
        self.opt, self.sched = self.learner.optimizer(self.model, int(cfg.train.steps))
        power, decay = getattr(self.learner, "ema_power", None), getattr(self.learner, "ema_decay", None)
        self.ema = EMA(self.model, power) if power else EMA(self.model, None, decay) if decay else None
        self.step = 0
        self.logger = build(cfg.logger, out_dir=str(self.out))

    def load_data(self, cfg: DictConfig):
        """The suite's training set: robot episodes and videos, or what the learner loads itself
        (``load_data(suite, tasks, data_root, demo_ids)``: PointPolicy's keypoint tracks)."""
        own = getattr(self.learner, "load_data", None)
        if own is not None:
            return own(cfg.suite, self.tasks, cfg.data.root, cfg.train.demo_ids)
        data = TrainingSet.load(cfg.suite, self.tasks, cfg.data.root, self.learner.cameras, self.learner.image_size,
                                self.learner.prompt_camera, cfg.train.max_episodes, cfg.train.demo_ids,
                                getattr(self.learner, "depth_cameras", ()), cfg.train.robot_data)
        return data.without_idle(cfg.train.idle_tolerance).weighted(cfg.train.task_weights)

    def resume(self) -> None:
        """Take up ``last.pt`` if a run with this config left one (another config: refused)."""
        for stale in self.out.glob(f".{LAST}.*.tmp"):
            stale.unlink()  # a write that a kill interrupted: never read
        path = self.out / LAST
        if not path.is_file():
            return
        ckpt = load(path)  # on the CPU; load_state_dict moves it to the model (and optimiser) device
        if comparable(ckpt["config"]) != comparable(self.config) or ckpt["data_fingerprint"] != self.data.fingerprint:
            if not self.cfg.train.overwrite:
                raise ValueError(f"{path} was trained with another config or training set; use another "
                                 "train.out_dir=..., or train.overwrite=true to move it aside")
            stamp = int(time.time())
            # The old run's curves go with its weights: metrics.jsonl is appended to, so left in
            # place it would show the old run's losses beside the new one's.
            for old in (path, self.out / METRICS, self.out / "loss.png"):
                if old.is_file():
                    shutil.move(str(old), str(old.with_suffix(f".{stamp}.bak")))
            log.warning("train.overwrite: %s trained with another config, moved aside (*.%d.bak)", path, stamp)
            return
        self.model.load_state_dict(ckpt["model"])
        self.opt.load_state_dict(ckpt["optimizer"])
        self.sched.load_state_dict(ckpt["scheduler"])
        if self.ema is not None:
            self.ema.load_state_dict(ckpt["ema"])
        set_rng_state(ckpt["rng"], self.rng)
        self.step = int(ckpt["step"])
        log.info("resumed %s at step %d", path, self.step)

    def checkpoint(self) -> Path:
        return save_atomic(dict(
            model=self.model.state_dict(), optimizer=self.opt.state_dict(), scheduler=self.sched.state_dict(),
            ema=self.ema.state_dict() if self.ema else None, step=self.step, rng=rng_state(self.rng),
            config=self.config, data_fingerprint=self.data.fingerprint, stats=self.data.stats,
            signature=self.data.signature, tasks=self.tasks, model_args=self.learner.model_args(),
            policy=self.cfg.policy.name, preset=self.cfg.policy.get("preset"),
            weights=getattr(self.learner, "weights_note", "random init"),
            data_summary=self.data.summary()), self.out / LAST)

    def train_step(self) -> dict:
        self.model.train()
        batch = self.learner.batch(self.data, self.rng, int(self.cfg.train.batch_size))
        loss, metrics = self.learner.loss(self.model, batch)
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        if self.cfg.train.grad_clip:
            torch.nn.utils.clip_grad_norm_(self.model.parameters(), float(self.cfg.train.grad_clip))
        self.opt.step()
        self.sched.step()
        if self.ema is not None:
            self.ema.update(self.model)
        return dict(loss=float(loss.detach()), lr=self.sched.get_last_lr()[0], **metrics)

    def run(self) -> Path:
        self.resume()
        steps, every = int(self.cfg.train.steps), int(self.cfg.train.checkpoint_every)
        self.logger.start(self.config, self.step)
        start, first = time.perf_counter(), self.step
        while self.step < steps:
            metrics = self.train_step()
            self.step += 1
            if self.step % int(self.cfg.train.log_every) == 0 or self.step == steps:
                rate = (self.step - first) / (time.perf_counter() - start)
                self.logger.log(self.step, dict(metrics, steps_per_s=rate))
                log.info("step %d/%d loss %.4f (%.2f steps/s)", self.step, steps, metrics["loss"], rate)
            if self.step % every == 0 or self.step == steps:
                self.checkpoint()
        if not (self.out / LAST).is_file():
            self.checkpoint()  # steps=0, or resumed at the end: still one checkpoint to evaluate
        self.logger.finish()
        plot_loss(self.out)
        return self.out / LAST


def train(cfg: DictConfig) -> Path:
    """Train `cfg.policy` on `cfg.suite`'s training set; the path of the final checkpoint."""
    path = Trainer(cfg).run()
    seed = f" train_seed={cfg.train.seed}" if int(cfg.train.seed) else ""  # seed S: <condition>/seedS/ (roboreel.sweeps)
    print(f"checkpoint: {path}\nevaluate it: python run.py -m suite={cfg.suite.name} policy={cfg.policy.name}{seed}")
    return path
