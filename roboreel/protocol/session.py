"""Setting up and executing one evaluation run (the body of a Hydra job)."""

from __future__ import annotations

import logging
import time

from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

import roboreel
from roboreel.banks.bank import restore
from roboreel.policies.base import Episode
from roboreel.protocol.cell import RolloutSpec, run_plan
from roboreel.protocol.records import RecordLog, record_path
from roboreel.protocol.rollout import run_episode
from roboreel.runner import (
    config_hash,
    results_root,
    suite_distract,
    suite_label,
    write_policy_meta,
)
from roboreel.tasks.distractors import DISTRACTOR_VERSION

log = logging.getLogger("roboreel")


class PolicyCannotAttempt(RuntimeError):
    """The policy's config does not list the task: its cell is N/A."""


def build(node, **kwargs):
    """`hydra.utils.instantiate`, re-raising the constructor's own error (not Hydra's wrapper).

    Our errors (a missing bank, an unknown name) carry the fix in their message; Hydra's
    InstantiationException would bury it under its own text.
    """
    try:
        return instantiate(node, **kwargs)
    except InstantiationException as exc:
        cause = exc.__cause__
        if cause is None:
            raise
        cause.add_note(f"(while building {node.get('_target_', node)} from the config)")
        raise cause from None


class RunSession:
    """Everything one run needs, built from the config through `_target_`."""

    def __init__(self, cfg: DictConfig):
        from roboreel.tasks import TASKS

        self.cfg, self.task = cfg, cfg.task.id
        TASKS.get(self.task)  # an unknown task fails here, listing the known ones
        self.label, self.distract = suite_label(cfg.suite), suite_distract(cfg.suite)
        tasks = cfg.policy.tasks
        if tasks is not None and self.task not in tasks:
            raise PolicyCannotAttempt(f"policy {cfg.policy.name} cannot attempt {self.task} (it attempts {list(tasks)})")
        self.bank = build(cfg.bank, task=self.task, distract=self.distract)
        self.policy = build(cfg.policy.model)
        self.demos = build(cfg.demos, task=self.task, condition=cfg.suite.demo_condition)
        e = cfg.eval
        self.plan = run_plan(e.run, e.rollouts, e.runs, with_demos=self.demos is not None)
        self.bank.entry(max(s.bank_entry for s in self.plan))  # too small a bank fails before the env is built
        assets = {k: build(v) for k, v in (cfg.task.assets or {}).items()}
        self.env = build(
            cfg.env, task=self.task, cameras=list(self.policy.cameras), distract=self.distract,
            max_episode_steps=cfg.task.max_episode_steps,
            env_kwargs=OmegaConf.to_container(cfg.task.env_kwargs, resolve=True), assets=assets,
        )
        root = results_root(cfg)
        write_policy_meta(root / self.label, cfg)
        # Records are checked against the entries they started from, not the bank file:
        # growing the bank (appending entries) leaves them valid and resumable.
        self.records = RecordLog(record_path(root, self.label, cfg.policy.name, self.task, e.run),
                                 config_hash(cfg), overwrite=cfg.overwrite, same_start=self.bank.started_record)
        self.versions = self._versions()

    def _versions(self) -> dict:
        import mani_skill
        import sapien

        uid = self.env.unwrapped.robot_uids
        return dict(roboreel=roboreel.__version__, mani_skill=mani_skill.__version__, sapien=sapien.__version__,
                    bank_sha256=self.bank.sha256, env_version=self.env.unwrapped.ENV_VERSION,
                    robot_visuals="lowpoly" if uid.endswith("lowpoly") else "original",
                    **({"distractor_version": DISTRACTOR_VERSION} if self.bank.distract else {}))

    def execute(self) -> float:
        """Run every planned rollout not yet recorded; returns the run's success rate (%)."""
        e, plan = self.cfg.eval, self.plan
        todo = [s for s in plan if s.rollout not in self.records.done]
        # A policy that does not watch the video (oracle, random, zero) is still paired with
        # its demo ids in the records, but no demo is rendered or decoded for it.
        if self.demos is not None and self.policy.uses_demo:
            self.demos.prepare(sorted({s.demo_id for s in plan}))
        if len(todo) < len(plan):
            log.info("resuming %s: %d of %d rollouts already recorded", self.records.path, len(plan) - len(todo), len(plan))
        bar = tqdm(todo, desc=f"{self.label}/{self.cfg.policy.name}/{self.task} run{e.run}",
                   disable=not e.progress_bar, unit="rollout", dynamic_ncols=True)
        for spec in bar:
            self.records.append(self.rollout(spec))
            bar.set_postfix(success=f"{self.success_rate():.1f}%")
        rate = self.success_rate()
        log.info("%s %s %s run %d: success %.1f%% over %d rollouts -> %s", self.label, self.cfg.policy.name,
                 self.task, e.run, rate, len(self.records.records), self.records.path)
        print(f"[roboreel] {self.label} {self.cfg.policy.name} {self.task} run {e.run}: "
              f"{rate:.1f}% success ({len(self.records.records)} rollouts)")
        return rate

    def success_rate(self) -> float:
        recs = self.records.records
        return 100.0 * sum(bool(r["success"]) for r in recs) / len(recs) if recs else float("nan")

    def rollout(self, spec: RolloutSpec) -> dict:
        """Restore the spec's bank entry, show it its demo, run the episode, return the record."""
        t0 = time.perf_counter()
        entry = self.bank.entry(spec.bank_entry)
        demo = self.demos.open(spec.demo_id) if self.demos is not None and self.policy.uses_demo else None
        obs, _ = restore(self.env, entry)
        episode = Episode(task=self.task, description=self.cfg.task.description, demo=demo,
                          action_space=self.env.action_space, seed=entry.seed,
                          env=self.env.unwrapped if self.policy.privileged else None,
                          info=dict(suite=self.label, run=spec.run, rollout=spec.rollout))
        out = run_episode(self.env, self.policy, episode, obs, self.cfg.eval.stop_on_success)
        return dict(task=self.task, suite=self.label, policy=self.cfg.policy.name, run=spec.run,
                    rollout=spec.rollout, bank_entry=spec.bank_entry, demo_id=spec.demo_id,
                    demo_stand_in=None if demo is None else bool(demo.stand_in),
                    success=out.success, success_once=out.success_once, steps=out.steps,
                    seconds=round(time.perf_counter() - t0, 4), failure_reason=out.failure_reason,
                    error=out.error, progress=out.progress, config_hash=self.records.config_hash,
                    versions=dict(self.versions, bank_entry_sha256=self.bank.entry_sha256(spec.bank_entry)))

    def close(self) -> None:
        for thing in (getattr(self, "policy", None), getattr(self, "env", None)):
            if thing is not None:
                thing.close()


__all__ = ["RunSession", "PolicyCannotAttempt"]
