"""Executors (`eval.executor=serial|workers|gpu`): where a run's rollouts are simulated.

- `serial`: one env in the job's process, rollouts in order (the reference).
- `workers`: `eval.workers=N` spawned processes running whole rollouts each (`pool.py`);
  `auto` is the free cores. Records (and the frames of filmed rollouts) come back to the
  job, the only writer of the run file and the videos.
- `gpu`: ManiSkill's GPU simulation, one sub-env per rollout in one process, the policy
  called once per step for the batch (`gpu.py`). Needs CUDA; refuses privileged policies.

On the CPU the executor never changes a record (tested): same actions, same final state.
Every executor hands the job's sink each record with the rollout's `Clip` (its frames, when
`eval.save_videos` films it; else None).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass

from hydra.utils import get_object
from omegaconf import DictConfig, OmegaConf

from roboreel.protocol.cell import RolloutSpec
from roboreel.protocol.records import RolloutRecord
from roboreel.protocol.videos import Clip
from roboreel.registry import Registry

EXECUTORS: Registry[Callable] = Registry("executor", hint="Set eval.executor=serial, workers or gpu.")
Sink = Callable[[RolloutRecord, Clip | None], None]  # the job's writer: a record and its frames (or None)


class ExecutorError(ValueError):
    """The executor cannot run this job as configured (the message says what to change)."""


@dataclass
class Job:
    """One run's work for an executor: the config, the per-run record fields, the rollouts to do."""

    cfg: DictConfig
    template: dict
    todo: list[RolloutSpec]
    demo_ids: dict[str, list[int]]  # task -> the demo ids shown from it (see cell.demo_keys)


def policy_class_attr(cfg: DictConfig, name: str, default=False):
    """A class attribute of the configured policy (privileged, watches) without building it."""
    try:
        target = get_object(cfg.policy.model._target_)
    except Exception:  # noqa: BLE001  (a factory function, or a bad target the build will report)
        return default
    return getattr(target, name, default)


def watches_demo(cfg: DictConfig) -> bool:
    """Whether the configured policy watches the demo, told from its config without building it:
    the target's `watches(model)` (a factory function carries one as an attribute)."""
    watches = policy_class_attr(cfg, "watches", None)
    return bool(watches(cfg.policy.model)) if callable(watches) else bool(policy_class_attr(cfg, "uses_demo"))


def preflight(cfg: DictConfig) -> None:
    """What would stop the policy's build (a missing checkpoint), raised from its config alone
    before the run renders demos or builds an env (`Policy.preflight`)."""
    check = policy_class_attr(cfg, "preflight", None)
    if callable(check):
        check(cfg.policy.model)


def resolve_workers(value, todo: int) -> int:
    """`eval.workers`: a positive count, or `auto` (the cores free now, at most one per rollout)."""
    if str(value) == "auto":
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
        busy = round(os.getloadavg()[0]) if hasattr(os, "getloadavg") else 0
        return max(1, min(cores - busy, cores, todo))
    try:
        n = int(value)
    except (TypeError, ValueError):
        n = 0
    if n < 1:
        raise ExecutorError(f"eval.workers={value!r}: give a number of worker processes >= 1, or eval.workers=auto "
                            "(the free cores); eval.executor=serial runs in this process")
    return n


def render_jobs(cfg: DictConfig, todo: int) -> int:
    """Processes rendering a run's missing stand-in demos: the workers' count for
    `eval.executor=workers` (the same files as one process), else 1."""
    return resolve_workers(cfg.eval.workers, todo) if cfg.eval.executor == "workers" else 1


def check(cfg: DictConfig) -> None:
    """Refuse, before anything runs, a job its executor cannot run (the error says what to use)."""
    from roboreel.protocol.simenvs import camera_render

    name = cfg.eval.executor
    EXECUTORS.get(name)
    camera_render(cfg)
    if name == "workers":
        resolve_workers(cfg.eval.workers, 1)
    if name == "gpu":
        from roboreel.protocol.physx import check_gpu

        check_gpu(cfg, privileged=bool(policy_class_attr(cfg, "privileged")))


@EXECUTORS.register("serial")
def serial(job: Job, sink: Sink) -> None:
    """The reference: one env and the policy in this process."""
    from roboreel.protocol.worker import RolloutWorker

    worker = RolloutWorker(job.cfg, job.template)
    try:
        worker.prepare_demos(job.demo_ids)
        for record in worker.run(job.todo):
            sink(record, worker.clip(record.rollout))
    finally:
        worker.close()


@EXECUTORS.register("workers")
def workers(job: Job, sink: Sink) -> None:
    """Whole rollouts in N spawned processes; this process writes the records."""
    from roboreel.protocol.pool import shared_pool

    n = resolve_workers(job.cfg.eval.workers, len(job.todo))
    cfg = OmegaConf.to_container(job.cfg, resolve=True)
    cfg.pop("hydra", None)
    shared_pool(n).run_job(cfg, job.template, job.demo_ids, job.todo, sink)


@EXECUTORS.register("gpu")
def gpu(job: Job, sink: Sink) -> None:
    """All of a run's rollouts as sub-envs of one ManiSkill GPU env."""
    from roboreel.protocol.gpu import GPUEnvs
    from roboreel.protocol.worker import RolloutWorker

    worker = RolloutWorker(job.cfg, job.template, envs=lambda c, cams: GPUEnvs(c, cams, num_envs=len(job.todo)))
    try:
        worker.prepare_demos(job.demo_ids)
        for record in worker.run(job.todo, refill=False):
            sink(record, worker.clip(record.rollout))
    finally:
        worker.close()
