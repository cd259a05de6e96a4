"""Worker processes for `eval.executor=workers`: whole rollouts each, only records (and clips) come back.

Each worker (a spawned process: no forked simulator or CUDA state) builds its own env and
policy copy from the job's config, then takes planned rollouts one at a time and sends
back each finished record, with the frames of a rollout `eval.save_videos` films (a
`Clip`, pickled with the message; else None); the parent is the only writer of the run file
and the videos. There is one message per rollout, none per step. The pool outlives a Hydra
job: a multirun's next job reuses the started processes (imports and libraries stay
loaded), which rebuild only their run's objects.

A worker that dies mid-rollout (killed, out of memory) loses only that rollout: the
parent lets the others finish theirs, records them, and raises `WorkerDied` naming the
rollout; re-running the job resumes.
"""

from __future__ import annotations

import atexit
import logging
import multiprocessing as mp
import os
import queue
import resource
from collections.abc import Callable, Sequence

from roboreel.protocol.cell import RolloutSpec
from roboreel.protocol.records import RolloutRecord
from roboreel.protocol.videos import Clip

log = logging.getLogger("roboreel")
POLL_S = 0.5


class WorkerDied(RuntimeError):
    """A worker process ended while it held a rollout."""


class WorkerFailed(RuntimeError):
    """A worker could not build its env or policy (the worker's error is in the message)."""


def peak_rss_mb() -> float:
    """This process's peak resident memory (MB).

    VmHWM, not getrusage: Linux carries ru_maxrss across fork and exec, so a spawned
    worker would report at least its parent's peak.
    """
    try:
        for line in open("/proc/self/status"):
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _next_message(inbox, parent: int):
    """The parent's next message, or None once the parent is gone (a killed job leaves no orphans)."""
    while True:
        try:
            return inbox.get(timeout=2.0)
        except queue.Empty:
            if os.getppid() != parent:
                return None


def _worker_main(k: int, inbox, outbox) -> None:
    """A worker's loop: ('job', cfg, template) rebuilds; ('rollout', spec) runs one; None ends."""
    # One core a worker. Lavapipe (software Vulkan) spreads one process's rendering over
    # every core; N workers each doing so oversubscribe the CPU (measured on 2 cores: two
    # cameras, 1.25x with its threads, more with one thread a worker).
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("LP_NUM_THREADS", "1")
    import torch
    from omegaconf import OmegaConf

    from roboreel.protocol.rollout import error_text
    from roboreel.protocol.worker import RolloutWorker

    torch.set_num_threads(1)
    worker, parent = None, os.getppid()
    while (msg := _next_message(inbox, parent)) is not None:
        kind, *args = msg
        try:
            if kind == "job":
                if worker is not None:
                    worker.close()
                worker = None
                cfg, template, demo_ids = args
                worker = RolloutWorker(OmegaConf.create(cfg), template)
                worker.prepare_demos(demo_ids)
                outbox.put(("ready", k, None, peak_rss_mb()))
            else:
                (spec,) = args
                (record,) = list(worker.run([RolloutSpec(**spec)]))
                outbox.put(("record", k, (record.to_json(), worker.clip(record.rollout)), peak_rss_mb()))
        except Exception as exc:  # noqa: BLE001  (reported to the parent, which raises it)
            outbox.put(("failed", k, error_text(exc), peak_rss_mb()))
    if worker is not None:
        worker.close()


class WorkerPool:
    """N spawned worker processes.

    Args:
        n: number of workers.
    """

    def __init__(self, n: int):
        ctx = mp.get_context("spawn")
        self.n, self.outbox = n, ctx.Queue()
        self.inboxes = [ctx.Queue() for _ in range(n)]
        self.procs = [ctx.Process(target=_worker_main, args=(k, self.inboxes[k], self.outbox), daemon=True,
                                  name=f"roboreel-worker-{k}") for k in range(n)]
        for p in self.procs:
            p.start()
        self.peak_rss_mb = [0.0] * n

    def alive(self) -> bool:
        return all(p.is_alive() for p in self.procs)

    def _get(self, holding: dict[int, RolloutSpec | str]) -> tuple:
        """The next message; raises WorkerDied if a worker holding work has ended."""
        while True:
            try:
                msg = self.outbox.get(timeout=POLL_S)
                self.peak_rss_mb[msg[1]] = max(self.peak_rss_mb[msg[1]], msg[3])
                return msg
            except queue.Empty:
                for k, held in holding.items():
                    if not self.procs[k].is_alive():
                        raise WorkerDied(k, held, self.procs[k].exitcode) from None

    def run_job(self, cfg: dict, template: dict, demo_ids: dict[str, list[int]], specs: Sequence[RolloutSpec],
                sink: Callable[[RolloutRecord, Clip | None], None]) -> None:
        """Run `specs` over the workers, handing each finished record and its clip to `sink` (in this process)."""
        for box in self.inboxes:
            box.put(("job", cfg, template, dict(demo_ids)))
        todo, holding = list(reversed(specs)), {k: "setup" for k in range(self.n)}
        try:
            while holding:
                kind, k, payload, _ = self._get(holding)
                if kind == "failed":
                    held = holding.pop(k)
                    raise WorkerFailed(f"worker {k} failed {_while_doing(held)}: {payload}")
                if kind == "record":
                    _deliver(payload, sink)
                del holding[k]
                if todo:
                    spec = todo.pop()
                    holding[k] = spec
                    self.inboxes[k].put(("rollout", spec.__dict__))
        except WorkerDied as died:
            k, held, code = died.args
            self._drain(holding, k, sink)
            raise WorkerDied(f"worker {k} (pid {self.procs[k].pid}) ended with exit code {code} {_while_doing(held)}; "
                             "the rollouts that finished are recorded. Re-run the same command to resume "
                             "(eval.executor=serial runs without workers).") from None
        except BaseException:
            self._drain(holding, None, sink)
            raise

    def _drain(self, holding: dict, dead: int | None, sink) -> None:
        """Let the live workers finish the rollouts they hold and record them, then stop the pool."""
        holding = {k: v for k, v in holding.items() if k != dead and self.procs[k].is_alive()}
        while holding:
            try:
                kind, k, payload, _ = self._get(holding)
            except WorkerDied as died:
                holding.pop(died.args[0], None)
                continue
            if kind == "record":
                _deliver(payload, sink)
            holding.pop(k, None)
        self.close()

    def close(self) -> None:
        for box, p in zip(self.inboxes, self.procs, strict=True):
            if p.is_alive():
                box.put(None)
        for p in self.procs:
            p.join(timeout=10)
            if p.is_alive():
                p.terminate()
                p.join(timeout=5)


def _deliver(payload: tuple, sink) -> None:
    line, clip = payload
    sink(RolloutRecord.from_json(line), clip)


def _while_doing(held) -> str:
    if isinstance(held, RolloutSpec):
        return f"while running rollout {held.rollout} (bank entry {held.bank_entry})"
    return "while building its env and policy"


_POOLS: dict[int, WorkerPool] = {}


def shared_pool(n: int) -> WorkerPool:
    """This process's pool of n workers, started on first use and reused by later jobs."""
    pool = _POOLS.get(n)
    if pool is None or not pool.alive():
        if pool is not None:
            pool.close()
        pool = _POOLS[n] = WorkerPool(n)
    return pool


def discard_pool(n: int) -> None:
    pool = _POOLS.pop(n, None)
    if pool is not None:
        pool.close()


@atexit.register
def _close_pools() -> None:
    for n in list(_POOLS):
        discard_pool(n)
