"""What one process needs to run rollouts of a run: env(s), policy, bank, demos.

The serial executor makes one `RolloutWorker` in the job's process; the workers executor
one in each worker process; the gpu executor one over ManiSkill's GPU sub-envs. Each
turns planned rollouts into `RolloutRecord`s through the same `RolloutLoop`, so the
executor never changes a record (tested).
"""

from __future__ import annotations

import gc
import logging
from collections.abc import Iterable, Iterator

from omegaconf import DictConfig

import roboreel.assets  # noqa: F401  (imported here, before freeze_gc, not first by the env build)
from roboreel.config import build
from roboreel.demos.dataset import BlankDemo
from roboreel.policies.base import Episode, as_batched
from roboreel.protocol.cell import RolloutSpec, shown_task
from roboreel.protocol.identity import horizon, run_label, suite_distract
from roboreel.protocol.provenance import run_versions  # noqa: I001  (with the code-commit reader, before freeze_gc)
from roboreel.protocol.records import RolloutRecord
from roboreel.protocol.rollout import RolloutLoop
from roboreel.protocol.simenvs import CPUEnvs, build_env
from roboreel.protocol.videos import Clip, FrameRecorder, saved_videos

log = logging.getLogger("roboreel")


def freeze_gc() -> None:
    """Collect, then move every object alive now (imports, the config, the policy) out of the
    collector's reach, so the full collection ManiSkill runs at every exact restore walks only
    the scenes made since. Called before each env is built, so no scene of a live env is frozen;
    the module imports what the env build and the version stamps would import later, so that it
    is frozen too (the measurements: results/bench/README.md).
    """
    gc.collect()
    gc.freeze()


class RolloutWorker:
    """Builds a run's env, policy, bank and demos in this process and runs rollouts.

    Args:
        cfg: the job's composed config.
        template: the per-run fields of every record (cell, identity, config hash, executor).
        envs: a ready `CPUEnvs` / `GPUEnvs` factory `(cfg, cameras) -> envs`; one CPU env by default.
    """

    def __init__(self, cfg: DictConfig, template: dict, envs=None):
        self.cfg, self.task, self.template = cfg, cfg.task.id, dict(template)
        self.label, distract = run_label(cfg), suite_distract(cfg.suite)
        self.bank = build(cfg.bank, task=self.task, distract=distract)
        self.policy = as_batched(build(cfg.policy.model))
        self._demos: dict = {}
        self.watch = cfg.suite.demo_condition is not None and self.policy.uses_demo
        freeze_gc()
        if envs is None:
            envs = lambda c, cams: CPUEnvs([build_env(c, cams)], cams)  # noqa: E731
        self.envs = envs(cfg, tuple(self.policy.cameras))
        self.spec = self.envs.spec(self.task, horizon(cfg))
        self.policy.setup(self.spec)
        self.action_space = self.spec.action_space()
        self.versions = run_versions(self.bank, self.envs.unwrapped(0), self.policy)
        self._stand_in: dict[int, bool | None] = {}
        save = saved_videos(cfg)
        self.recorder = FrameRecorder(self.envs, save, self.spec.control_freq) if save else None

    def demos(self, task: str):
        """The evaluation demos of `task` in the suite's condition (a shuffled run shows other tasks')."""
        if task not in self._demos:
            self._demos[task] = build(self.cfg.demos, task=task, condition=self.cfg.suite.demo_condition)
        return self._demos[task]

    def prepare_demos(self, keys: dict[str, list[int]]) -> None:
        """Open (after rendering any missing stand-ins) the demos a run shows: task -> ids."""
        if self.watch:
            for task, ids in keys.items():
                self.demos(task).prepare(sorted(ids))

    def episode(self, spec: RolloutSpec, i: int) -> Episode:
        entry = self.bank.entry(spec.bank_entry)
        demo = self.demos(spec.demo_task or self.task).open(spec.demo_id) if self.watch and spec.demo_id is not None else None
        self._stand_in[spec.rollout] = None if demo is None else bool(demo.stand_in)
        if demo is not None and spec.demo_mode == "blank":
            demo = BlankDemo(demo)
        return Episode(task=self.task, description=self.cfg.task.description, demo=demo,
                       action_space=self.action_space, seed=entry.seed,
                       env=self.envs.unwrapped(i) if self.policy.privileged else None,
                       info=dict(suite=self.label, run=spec.run, rollout=spec.rollout, bank_entry=spec.bank_entry))

    def run(self, specs: Iterable[RolloutSpec], refill: bool = True) -> Iterator[RolloutRecord]:
        """Run the planned rollouts; yield each record as its rollout finishes."""
        # Judged only where the scene can judge another task than its own (the cube tasks): elsewhere the
        # shown task of a paired run is the task itself, and its verdict the success column again.
        judges_others = len(self.envs.unwrapped(0).judged_tasks()) > 1
        loop = RolloutLoop(self.envs, self.policy, self.bank.entry, self.episode,
                           stop_on_success=self.cfg.eval.stop_on_success, refill=refill, recorder=self.recorder,
                           shown_task=(lambda spec: shown_task(spec, self.task)) if judges_others else None)
        for spec, out in loop.run(specs):
            yield RolloutRecord(
                **self.template, run=spec.run, rollout=spec.rollout, bank_entry=spec.bank_entry,
                demo_id=spec.demo_id, demo_task=spec.demo_task, demo_mode=spec.demo_mode, demo_stand_in=self._stand_in.pop(spec.rollout, None),
                **vars(out), sim_backend=self.envs.sim_backend, num_envs=self.envs.num_envs,
                versions=dict(self.versions, bank_entry_sha256=self.bank.entry_sha256(spec.bank_entry)))

    def clip(self, rollout: int) -> Clip | None:
        """The frames of a finished rollout that `eval.save_videos` films, handed over once (else None).

        An executor takes it right after the rollout's record, so at most the rollouts in flight
        hold frames.
        """
        return self.recorder.take(rollout) if self.recorder is not None else None

    def close(self) -> None:
        for part in (getattr(self, "policy", None), getattr(self, "envs", None)):
            if part is not None:
                part.close()
