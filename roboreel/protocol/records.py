"""The record log of one run: one flushed JSON line per finished rollout.

A killed job loses at most the rollout in flight (each line is written with one
`write`, flushed and fsynced; a torn last line is ignored on reading). Re-running the
same job resumes: rollouts already in the file are skipped. Records made with another
config (a different config hash) are never mixed in: the job refuses and says how to
proceed, or, with `overwrite=true`, moves the old file aside first.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

RECORD_KEYS = (
    "task", "suite", "policy", "run", "rollout", "bank_entry", "demo_id", "demo_stand_in",
    "success", "success_once", "steps", "seconds", "failure_reason", "error", "progress",
    "config_hash", "versions",
)
FAILURE_REASONS = (None, "timeout", "policy_error", "env_error")


class ConfigMismatchError(RuntimeError):
    """The records already in a run file were made with a different config."""


def record_path(results_dir: str | Path, label: str, policy: str, task: str, run: int) -> Path:
    """`<results_dir>/<suite label>/<policy>/<task>/run<K>.jsonl`."""
    return Path(results_dir) / label / policy / task / f"run{run}.jsonl"


def _read_lines(path: Path) -> list[dict]:
    out = []
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                continue  # the torn last line of a killed job
    return out


def _mismatch(existing: list[dict], config_hash: str, same_start) -> str | None:
    hashes = {r.get("config_hash") for r in existing}
    if existing and hashes != {config_hash}:
        return f"with config {sorted(map(str, hashes))}, this job's config is {config_hash}"
    moved = [r.get("bank_entry") for r in existing if same_start is not None and not same_start(r)]
    if moved:
        return (f"from bank entries {moved[:5]} that the current bank no longer holds as they were "
                "(the bank was rebuilt, not grown)")
    return None


class RecordLog:
    """Appends records to a run file, resuming from what it already holds.

    Args:
        path: the run's `.jsonl` file.
        config_hash: hash of the results-relevant config (`roboreel.runner.config_hash`).
        overwrite: move a file with other-config records aside instead of refusing.
        same_start: whether a record started from the state this job would start it from
            (the session compares bank entry digests); records failing it are a mismatch too.
    """

    def __init__(self, path: Path, config_hash: str, overwrite: bool = False, same_start=None):
        self.path, self.config_hash = Path(path), config_hash
        self.path.parent.mkdir(parents=True, exist_ok=True)
        existing = _read_lines(self.path) if self.path.exists() else []
        problem = _mismatch(existing, config_hash, same_start)
        if problem:
            if not overwrite:
                raise ConfigMismatchError(
                    f"{self.path} holds records made {problem}. Use a new results_dir=..., or pass "
                    "overwrite=true to move the old file aside (it is kept as <name>.<time>.bak).")
            self.path.rename(self.path.with_name(f"{self.path.name}.{time.strftime('%Y%m%d-%H%M%S')}.bak"))
            existing = []
        self.records = existing
        self.done = {int(r["rollout"]) for r in existing}
        self._truncate_torn_tail()

    def _truncate_torn_tail(self) -> None:
        # A torn final line would glue onto the next append; cut the file back to its last newline.
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            with open(self.path, "r+b") as fh:
                fh.truncate(data.rfind(b"\n") + 1)

    def append(self, record: dict) -> None:
        """Write one complete record as a single flushed line."""
        missing = [k for k in RECORD_KEYS if k not in record]
        if missing:
            raise ValueError(f"record lacks keys {missing}")
        line = json.dumps({k: record[k] for k in RECORD_KEYS}, sort_keys=False) + "\n"
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())
        self.records.append(record)
        self.done.add(int(record["rollout"]))
