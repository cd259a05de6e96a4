"""Setting up and executing one evaluation run (the body of a Hydra job).

The session owns what is the run's alone: its plan (which bank entry and demo each
rollout gets), its record log (resume, refusals, the run-file lock) and the per-run
fields of every record. Where the rollouts are simulated is the executor's business
(`roboreel.protocol.executors`); the session hands it the rollouts still to do and writes
each record it gets back, with the video of a rollout `eval.save_videos` films
(`roboreel.protocol.videos`). At the end it updates the cell's contact sheet and hands the
run to the configured logger (`logger=none|wandb`, `roboreel.training.loggers`) once.
"""

from __future__ import annotations

import hashlib
import logging

from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from roboreel.config import build
from roboreel.protocol import executors
from roboreel.protocol.cell import demo_keys, run_plan
from roboreel.protocol.identity import (
    config_hash,
    record_path,
    results_root,
    run_label,
    suite_distract,
)
from roboreel.protocol.records import RecordLog, RolloutRecord, record_template, write_policy_meta
from roboreel.protocol.videos import Clip, RunVideos, demo_strip, saved_videos
from roboreel.protocol.visuals import demo_pool, resolve_demo_pool, resolve_visuals

log = logging.getLogger("roboreel")


class PolicyCannotAttempt(RuntimeError):
    """The policy's config does not list the task: its cell is N/A."""


class RunSession:
    """One run: its plan, its record log, and the executor that fills it."""

    def __init__(self, cfg: DictConfig):
        from roboreel.tasks import TASKS

        self.cfg, self.task = cfg, cfg.task.id
        TASKS.get(self.task)  # an unknown task fails here, listing the known ones
        self.label, self.distract = run_label(cfg), suite_distract(cfg.suite)
        tasks = cfg.policy.tasks
        if tasks is not None and self.task not in tasks:
            raise PolicyCannotAttempt(f"policy {cfg.policy.name} cannot attempt {self.task} (it attempts {list(tasks)})")
        reused = (OmegaConf.select(cfg, "policy.reuses", default=None) or {}).get(cfg.suite.name)
        if reused:
            raise PolicyCannotAttempt(
                f"policy {cfg.policy.name} trains on nothing, so its {cfg.suite.name} cell is its {reused} cell (the "
                f"same scenes and videos): not run again. python run.py suite={reused} policy={cfg.policy.name} "
                f"task={self.task} runs it; the {cfg.suite.name} table reads those records (footnoted)")
        # Before anything reads them: the hash, the records, the demos and the workers see the
        # camera and demo sizes the policy's checkpoint implies, never null, and a shuffled run's
        # pool of videos the tasks it was trained on.
        resolve_visuals(cfg)
        resolve_demo_pool(cfg)
        executors.check(cfg)  # a bad executor setting fails before anything is built
        self.bank = build(cfg.bank, task=self.task, distract=self.distract)
        e = cfg.eval
        self.plan = run_plan(e.run, e.rollouts, e.runs, with_demos=cfg.suite.demo_condition is not None,
                             bank_size=len(self.bank), task=self.task, demo=e.demo,
                             tasks=demo_pool(cfg))
        self.bank.entry(max(s.bank_entry for s in self.plan))  # too small a bank fails before any env is built
        root = results_root(cfg)
        write_policy_meta(root / self.label, cfg)
        # Records are checked against the entries they started from, not the bank file:
        # growing the bank (appending entries) leaves them valid and resumable.
        self.records = RecordLog(record_path(root, self.label, cfg.policy.name, self.task, e.run),
                                 config_hash(cfg), overwrite=cfg.overwrite, same_start=self.bank.started_record,
                                 retry_errors=e.retry_errors)
        p = cfg.policy
        self.template = record_template(
            task=self.task, suite=self.label, policy=p.name, family=p.family, order=int(p.order),
            preset=OmegaConf.select(cfg, "policy.preset", default=None),
            criterion=OmegaConf.select(cfg, "task.criterion", default="paper"),
            config_hash=self.records.config_hash, executor=e.executor)
        self.cell = self.records.path.parent
        self.videos = RunVideos(self.cell, e.run) if saved_videos(cfg) else None
        if self.videos is not None:
            self.videos.prune(self.records.done)
        self.logger = build(cfg.logger, out_dir=str(self.cell)) if cfg.get("logger") is not None else None
        self._demos: dict = {}

    def execute(self) -> float:
        """Run every planned rollout not yet recorded; returns the run's success rate (%)."""
        e, plan = self.cfg.eval, self.plan
        todo = [s for s in plan if s.rollout not in self.records.done]
        if len(todo) < len(plan):
            log.info("resuming %s: %d of %d rollouts already recorded", self.records.path, len(plan) - len(todo), len(plan))
        demo_ids = demo_keys(plan, self.task)
        if todo:
            executors.preflight(self.cfg)  # a missing checkpoint before minutes of demo rendering
        self._render_demos(demo_ids)
        bar = tqdm(total=len(todo), desc=f"{self.label}/{self.cfg.policy.name}/{self.task} run{e.run}",
                   disable=not e.progress_bar, unit="rollout", dynamic_ncols=True)

        def sink(record: RolloutRecord, clip: Clip | None = None) -> None:
            self.records.append(record)
            if clip is not None:
                self._save_video(record, clip)
            bar.update(1)
            bar.set_postfix(success=f"{self.records.success_rate():.1f}%")

        try:
            if todo:
                executors.EXECUTORS.get(e.executor)(executors.Job(self.cfg, self.template, todo, demo_ids), sink)
        finally:
            bar.close()
        rate = self.records.success_rate()
        n = len(self.records.records)
        log.info("%s %s %s run %d: success %.1f%% over %d rollouts -> %s", self.label, self.cfg.policy.name,
                 self.task, e.run, rate, n, self.records.path)
        print(f"[roboreel] {self.label} {self.cfg.policy.name} {self.task} run {e.run}: {rate:.1f}% success ({n} rollouts)")
        self._report(rate)
        return rate

    def _save_video(self, record: RolloutRecord, clip: Clip) -> None:
        """The rollout's MP4, beside the demo it was shown; a video that fails is lost with a warning."""
        if self.videos is None:
            return
        try:
            self.videos.write(record, clip, self._demo_strip(record, next(iter(clip.frames.values())).shape[1]))
        except Exception as exc:  # noqa: BLE001  (the record is written; a video is a convenience)
            log.warning("rollout %d: video not written (%s: %s)", record.rollout, type(exc).__name__, exc)

    def _demo_strip(self, record: RolloutRecord, height: int):
        """The frames of the demo the policy watched in this rollout (a blank run's are black), or None."""
        demos = self._demos.get(record.demo_task or self.task)
        if record.demo_id is None or demos is None:  # no video shown, or a policy that does not watch it
            return None
        from roboreel.demos.dataset import BlankDemo

        demo = demos.open(record.demo_id)
        return demo_strip(BlankDemo(demo) if record.demo_mode == "blank" else demo, demos.cameras[0], height)

    def _report(self, rate: float) -> None:
        """After the run: the cell's contact sheet, then the logger's one entry for the run."""
        videos = [] if self.videos is None else self.videos.paths()
        if self.videos is not None:
            try:
                self.videos.sheet()  # every run's videos on disk, so a cell's sheet grows run by run
            except Exception as exc:  # noqa: BLE001  (the run is complete; the sheet is a convenience)
                log.warning("contact sheet not written (%s: %s)", type(exc).__name__, exc)
        if self.logger is not None:
            config = OmegaConf.to_container(self.cfg, resolve=True)
            config.pop("hydra", None)
            cell = f"{self.label}/{self.cfg.policy.name}/{self.task}"
            name = f"{cell}/run{self.cfg.eval.run}"
            # One wandb run per evaluation run and config: a re-run (a resumed or finished job)
            # logs into the same run id, which wandb resumes, instead of a second run of that name.
            run_id = hashlib.sha1(f"{name}:{self.records.config_hash}".encode()).hexdigest()[:16]
            self.logger.log_run(config=config, records=list(self.records.records), success_rate=rate,
                                videos=videos, group=cell, name=name, run_id=run_id)

    def _render_demos(self, keys: dict[str, list[int]]) -> None:
        """Render missing stand-in demos once, here, before any executor opens them.

        A policy that does not watch the video (oracle, random, zero) is still paired with
        its demo ids in the records, but no demo is rendered or decoded for it.
        """
        if not keys or not executors.watches_demo(self.cfg):
            return
        for task, ids in keys.items():
            demos = build(self.cfg.demos, task=task, condition=self.cfg.suite.demo_condition)
            if demos is not None:
                demos.prepare(ids, jobs=executors.render_jobs(self.cfg, len(ids)))
                self._demos[task] = demos  # the videos read the demos shown from here

    def close(self) -> None:
        records = getattr(self, "records", None)
        if records is not None:
            records.close()


__all__ = ["RunSession", "PolicyCannotAttempt"]
