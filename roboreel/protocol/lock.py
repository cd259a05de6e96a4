"""One writer per run file: a lock file naming its holder's host and pid.

Two jobs on one run file (a requeued SLURM job beside its original still running)
would record every rollout twice. The lock is `<run file>.lock`, created atomically
(`O_CREAT | O_EXCL`, which holds on NFS v3+ and Lustre as on a local disk); the second
job reads who holds it and refuses. A lock left by a dead process on this host (a job
killed with SIGKILL) is stale: it is taken over with a warning. A lock held from another
host cannot be checked from here, so it is refused with the command to clear it.
"""

from __future__ import annotations

import json
import logging
import os
import socket
import time
from pathlib import Path

log = logging.getLogger("roboreel")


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


class RunFileLock:
    """The lock of one run file.

    Args:
        run_file: the `.jsonl` file the lock guards.
    """

    def __init__(self, run_file: Path):
        self.path = Path(f"{run_file}.lock")
        self.held = False

    def _holder(self) -> dict:
        try:
            return json.loads(self.path.read_text())
        except (OSError, json.JSONDecodeError):
            return {}  # being written this instant, or torn: treated as held

    def _create(self) -> bool:
        me = dict(host=socket.gethostname(), pid=os.getpid(), since=time.strftime("%Y-%m-%dT%H:%M:%S"))
        try:
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            return False
        with os.fdopen(fd, "w") as fh:
            fh.write(json.dumps(me) + "\n")
        return True

    def acquire(self) -> None:
        """Take the lock, taking over a stale one; raise `RunFileLocked` if a live job holds it."""
        if self._create():
            self.held = True
            return
        holder = self._holder()
        host, pid = holder.get("host"), holder.get("pid")
        if host == socket.gethostname() and isinstance(pid, int) and pid != os.getpid() and not _pid_alive(pid):
            log.warning("taking over the stale lock %s (pid %d on %s is gone)", self.path, pid, host)
            self.path.unlink(missing_ok=True)
            if self._create():
                self.held = True
                return
            holder = self._holder()  # another job took it over first
        raise RunFileLocked(
            f"{self.path.with_suffix('')} is being written by another job (pid {holder.get('pid', '?')} on "
            f"{holder.get('host', '?')} since {holder.get('since', '?')}); this job exits so that no rollout is "
            f"recorded twice. If that job is dead (on another host), remove {self.path} and re-run.")

    def release(self) -> None:
        if self.held:
            self.path.unlink(missing_ok=True)
            self.held = False
