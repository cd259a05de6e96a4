"""One writer per run file: a lock file naming its holder (host, pid, SLURM job).

Two jobs on one run file would record every rollout twice. The lock is `<run file>.lock`,
created atomically (`O_CREAT | O_EXCL`, which holds on NFS v3+ and Lustre as on a local
disk); a second job reads who holds it and refuses. A lock is stale, and taken over with
a warning, when its holder is

- an earlier incarnation of this very SLURM job (same job id, a lower
  `SLURM_RESTART_COUNT`): a job requeued after preemption, a timeout or a node failure,
  wherever it lands; SLURM never runs two incarnations of a job at once;
- a dead process on this host (a job killed with SIGKILL);
- a SLURM job that `squeue` reports as no longer running (ended, or pending again).

Anything else held from another host cannot be checked from here: it is refused with the
command to clear it. Taking over goes through a second exclusive file, so two jobs that
both find the same lock stale never both take it.
"""

from __future__ import annotations

import json
import logging
import os
import socket
import time
import uuid
from pathlib import Path

from roboreel.slurm import SLURM_ACTIVE_STATES, same_slurm_job, slurm_identity, slurm_job_state

log = logging.getLogger("roboreel")

# A takeover guard older than this was left by a job killed mid-takeover.
TAKEOVER_GUARD_S = 60.0


class RunFileLocked(RuntimeError):
    """Another live job holds the run file."""


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, owned by another user
        return True
    return True


def _describe(holder: dict) -> str:
    slurm = holder.get("slurm") or {}
    job = f", SLURM job {slurm['job_id']} restart {slurm.get('restart_count', 0)}" if slurm.get("job_id") else ""
    return f"pid {holder.get('pid', '?')} on {holder.get('host', '?')}{job} since {holder.get('since', '?')}"


def stale_reason(holder: dict, me: dict, job_state=None) -> str | None:
    """Why `holder` (a lock's contents) no longer writes, seen by `me`; None while it may.

    Args:
        holder: the lock file's contents (host, pid, slurm).
        me: what this process would write there.
        job_state: asks SLURM for a job's state (`slurm_job_state` by default).
    """
    job_state = job_state or slurm_job_state
    host, pid, slurm = holder.get("host"), holder.get("pid"), holder.get("slurm")
    if not isinstance(pid, int):
        return None  # being written this instant, or torn: treated as held
    if same_slurm_job(slurm, me.get("slurm")):
        if int(slurm.get("restart_count") or 0) < me["slurm"]["restart_count"]:
            return f"it is an earlier incarnation of this SLURM job ({_describe(holder)}): the job was requeued"
    if host == me["host"] and pid != me["pid"] and not _pid_alive(pid):
        return f"pid {pid} on {host} is gone"
    if slurm and slurm.get("job_id") and not same_slurm_job(slurm, me.get("slurm")):
        state = job_state(slurm["job_id"])
        if state is not None and state.split()[0].rstrip("+") not in SLURM_ACTIVE_STATES:
            return f"its SLURM job {slurm['job_id']} is {state}, no longer running"
    return None


def _claim(guard: Path) -> bool:
    """Create `guard` exclusively; one left by a job killed mid-takeover expires."""
    for _ in range(2):
        try:
            os.close(os.open(guard, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644))
            return True
        except FileExistsError:
            try:
                if time.time() - guard.stat().st_mtime <= TAKEOVER_GUARD_S:
                    return False
                guard.unlink()
            except FileNotFoundError:
                pass
    return False


class RunFileLock:
    """The lock of one run file.

    Args:
        run_file: the `.jsonl` file the lock guards.
        environ: where to read this job's SLURM identity (the process environment by default).
    """

    def __init__(self, run_file: Path, environ=None):
        self.path = Path(f"{run_file}.lock")
        self.held = False
        self.me = dict(host=socket.gethostname(), pid=os.getpid(), slurm=slurm_identity(environ),
                       token=uuid.uuid4().hex)

    def _holder(self) -> dict:
        try:
            return json.loads(self.path.read_text())
        except (OSError, json.JSONDecodeError):
            return {}  # being written this instant, or torn: treated as held

    def _create(self) -> bool:
        me = dict(self.me, since=time.strftime("%Y-%m-%dT%H:%M:%S"))
        try:
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            return False
        with os.fdopen(fd, "w") as fh:
            fh.write(json.dumps(me) + "\n")
        return True

    def _take_over(self, stale: dict, reason: str) -> bool:
        # Only the job holding the guard may delete the lock, and only the holder it judged stale.
        guard = Path(f"{self.path}.takeover")
        if not _claim(guard):
            return False
        try:
            if self._holder() != stale:
                return False  # another job took it over first
            log.warning("taking over the stale lock %s (%s)", self.path, reason)
            self.path.unlink(missing_ok=True)
            return self._create()
        finally:
            guard.unlink(missing_ok=True)

    def acquire(self) -> None:
        """Take the lock, taking over a stale one; raise `RunFileLocked` if a live job holds it."""
        if self._create():
            self.held = True
            return
        holder = self._holder()
        reason = stale_reason(holder, self.me)
        if reason and self._take_over(holder, reason):
            self.held = True
            return
        holder = self._holder() or holder
        raise RunFileLocked(
            f"{self.path.with_suffix('')} is being written by another job ({_describe(holder)}); this job "
            f"exits so that no rollout is recorded twice. If that job is dead (on another host), remove "
            f"{self.path} and re-run.")

    def release(self) -> None:
        """Remove the lock if it is still this job's (a job judged stale may have lost it)."""
        if not self.held or not self.path.exists():
            self.held = False
            return
        holder = self._holder()
        if holder.get("token") == self.me["token"]:
            self.path.unlink(missing_ok=True)
        else:
            log.warning("%s was taken over by another job (%s): left in place", self.path, _describe(holder))
        self.held = False
