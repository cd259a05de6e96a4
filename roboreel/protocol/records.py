"""The one record type, and the record log of one run: one flushed JSON line per rollout.

`RolloutRecord` is what the executors produce, what `RecordLog` writes, what the
aggregator (`roboreel.results.frame`) and the oracle report read: its fields are the
schema, in one place. A killed job loses at most the rollouts in flight (each line is
written with one `write`, flushed and fsynced; a torn last line is ignored on reading).
Re-running the same job resumes: rollouts already in the file are skipped. Records made
with another config (a different config hash) are never mixed in: the job refuses and
says how to proceed, or, with `overwrite=true`, moves the old file aside first. Errored
rollouts (`policy_error`, `env_error`: a policy server that was down, a bug fixed since) are
records like any other, until `eval.retry_errors=true` moves them aside and runs them again.
A run file has one writer at a time (`RunFileLock`): a second job on it refuses. Beside the
run files of a label, each policy's ``policy.json`` (`write_policy_meta`) places its row.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from roboreel.protocol.identity import record_path
from roboreel.protocol.lock import RunFileLock

FAILURE_REASONS = (None, "timeout", "policy_error", "env_error")
ERROR_REASONS = frozenset({"policy_error", "env_error"})  # the rollout broke: not the policy's result on the task

log = logging.getLogger("roboreel")


@dataclass
class RolloutRecord:
    """One finished rollout.

    Cell and plan: task, suite (the label), policy, family / order / preset (the row's
    place in a table), criterion, run, rollout, bank_entry, demo_id, demo_task (the task whose
    video was shown, when not its own), demo_mode (paired, shuffled, blank), demo_stand_in.
    Outcome: success (at the episode's end), success_once, shown_task_success (the success,
    under the run's criterion, of the task whose video was shown, its own when paired, on the final state; None
    where the scene cannot judge it, no video or a blank one was shown, or the rollout errored),
    steps, seconds, failure_reason
    (one of `FAILURE_REASONS`), error, progress (the task's partial progress), policy_info
    (the policy's own notes: a plan, a count, a server message), latency_ms (mean wall
    time of one policy call, per chunk). Reproduction: action_sha256 (every executed
    action, in order), final_state_sha256 (the simulator state at the end), sim_backend,
    num_envs (sub-envs stepped together), executor, config_hash, versions.
    """

    task: str
    suite: str
    policy: str
    run: int
    rollout: int
    bank_entry: int
    success: bool
    family: str | None = None
    order: int | None = None
    preset: str | None = None
    criterion: str = "paper"
    demo_id: int | None = None
    demo_task: str | None = None
    demo_mode: str = "paired"
    demo_stand_in: bool | None = None
    success_once: bool = False
    shown_task_success: bool | None = None
    steps: int = 0
    seconds: float = 0.0
    failure_reason: str | None = None
    error: str | None = None
    progress: dict = field(default_factory=dict)
    policy_info: dict = field(default_factory=dict)
    latency_ms: float | None = None
    action_sha256: str | None = None
    final_state_sha256: str | None = None
    sim_backend: str = "physx_cpu"
    num_envs: int = 1
    executor: str = "serial"
    config_hash: str | None = None
    versions: dict = field(default_factory=dict)

    def to_json(self) -> str:
        """One line of JSON (no newline), fields in declaration order."""
        return json.dumps(dataclasses.asdict(self), sort_keys=False, allow_nan=False)

    @classmethod
    def from_dict(cls, data: dict) -> RolloutRecord:
        """A record from its JSON object; fields older records lack take their defaults.

        Raises:
            ValueError: a required field is missing or a key is not a record field.
        """
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"record has keys {unknown} that RolloutRecord does not define")
        required = [f.name for f in dataclasses.fields(cls)
                    if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
        missing = [k for k in required if k not in data]
        if missing:
            raise ValueError(f"record lacks the required fields {missing}")
        return cls(**data)

    @classmethod
    def from_json(cls, line: str) -> RolloutRecord:
        return cls.from_dict(json.loads(line))

    def path(self, results_dir: str | Path) -> Path:
        """The run file this record belongs in."""
        return record_path(results_dir, self.suite, self.policy, self.task, self.run)


class ConfigMismatchError(RuntimeError):
    """The records already in a run file were made with a different config."""


def read_run_file(path: Path) -> list[RolloutRecord]:
    """Every complete record of a run file. The torn last line of a killed job is skipped; any other
    line that is not a record is skipped with a warning naming it (its rollout runs again on resume)."""
    out = []
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    for number, line in enumerate(lines, start=1):
        try:
            out.append(RolloutRecord.from_json(line))
        except json.JSONDecodeError:
            if number < len(lines) and line.strip():
                log.warning("%s:%d: skipping a line that is not a record (not JSON); its rollout, if it was "
                            "one, runs again", path, number)
    return out


def _mismatch(existing: list[RolloutRecord], config_hash: str, same_start) -> str | None:
    hashes = {r.config_hash for r in existing}
    if existing and hashes != {config_hash}:
        return f"with config {sorted(map(str, hashes))}, this job's config is {config_hash}"
    moved = [r.bank_entry for r in existing if same_start is not None and not same_start(r)]
    if moved:
        return (f"from bank entries {moved[:5]} that the current bank no longer holds as they were "
                "(the bank was rebuilt, not grown)")
    return None


class RecordLog:
    """Appends records to a run file, resuming from what it already holds.

    Holds the run file's lock from construction to `close()`: a second job on the same
    file (a requeued job beside its original) refuses instead of duplicating rollouts.

    Args:
        path: the run's `.jsonl` file.
        config_hash: hash of the results-relevant config (`identity.config_hash`).
        overwrite: move a file with other-config records aside instead of refusing.
        same_start: whether a record started from the state this job would start it from
            (the session compares bank entry digests); records failing it are a mismatch too.
        retry_errors: run the errored rollouts again; their records move to
            ``<name>.<time>.errors`` (kept; the tables read ``run<K>.jsonl`` only).
    """

    def __init__(self, path: Path, config_hash: str, overwrite: bool = False, same_start=None,
                 retry_errors: bool = False):
        self.path, self.config_hash = Path(path), config_hash
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.lock = RunFileLock(self.path)
        self.lock.acquire()
        try:
            self._load(overwrite, same_start)
            if retry_errors:
                self._set_errors_aside()
        except BaseException:
            self.lock.release()
            raise

    def _set_errors_aside(self) -> None:
        """Rewrite the run file without its errored records' lines, which go to a side file first
        (a crash in between leaves them twice, never lost); every other line is kept as it was."""
        errored = {r.rollout for r in self.records if r.failure_reason in ERROR_REASONS}
        if not errored:
            return
        lines = self.path.read_text(encoding="utf-8").splitlines(keepends=True)
        moved = [_rollout_of(line) in errored for line in lines]
        aside = self.path.with_name(f"{self.path.name}.{time.strftime('%Y%m%d-%H%M%S')}.errors")
        _write_lines(aside, [line for line, m in zip(lines, moved, strict=True) if m], "a")  # a second retry within the second appends
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        _write_lines(tmp, [line for line, m in zip(lines, moved, strict=True) if not m])
        os.replace(tmp, self.path)
        self.records = [r for r in self.records if r.rollout not in errored]
        self.done -= errored
        log.warning("%s: %d errored rollouts (%s) run again; their records are kept in %s", self.path, len(errored),
                    ", ".join(map(str, sorted(errored)[:10])), aside.name)

    def _load(self, overwrite: bool, same_start) -> None:
        existing = read_run_file(self.path) if self.path.exists() else []
        problem = _mismatch(existing, self.config_hash, same_start)
        if problem:
            if not overwrite:
                raise ConfigMismatchError(
                    f"{self.path} holds records made {problem}. Use a new results_dir=..., or pass "
                    "overwrite=true to move the old file aside (it is kept as <name>.<time>.bak).")
            self.path.rename(self.path.with_name(f"{self.path.name}.{time.strftime('%Y%m%d-%H%M%S')}.bak"))
            existing = []
        self.records: list[RolloutRecord] = existing
        self.done = {r.rollout for r in existing}
        self._truncate_torn_tail()

    def _truncate_torn_tail(self) -> None:
        # A torn final line would glue onto the next append; cut the file back to its last newline.
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            with open(self.path, "r+b") as fh:
                fh.truncate(data.rfind(b"\n") + 1)

    def append(self, record: RolloutRecord) -> None:
        """Write one complete record as a single flushed line."""
        if not isinstance(record, RolloutRecord):
            raise TypeError(f"RecordLog takes RolloutRecord, got {type(record).__name__}")
        if record.failure_reason not in FAILURE_REASONS:
            raise ValueError(f"failure_reason {record.failure_reason!r} is not one of {FAILURE_REASONS}")
        line = record.to_json() + "\n"
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())
        self.records.append(record)
        self.done.add(record.rollout)

    def success_rate(self) -> float:
        """Percent of recorded rollouts that succeeded (NaN for none)."""
        recs = self.records
        return 100.0 * sum(r.success for r in recs) / len(recs) if recs else float("nan")

    def close(self) -> None:
        self.lock.release()


def _rollout_of(line: str) -> int | None:
    """The rollout a run-file line records (None for a line that is no record)."""
    try:
        return json.loads(line).get("rollout")
    except (json.JSONDecodeError, AttributeError):
        return None


def _write_lines(path: Path, lines: list[str], mode: str = "w") -> None:
    with open(path, mode, encoding="utf-8") as fh:
        fh.writelines(lines)
        fh.flush()
        os.fsync(fh.fileno())


def record_template(**fields: Any) -> dict:
    """Check that `fields` are record fields (the session's per-run part of every record)."""
    names = {f.name for f in dataclasses.fields(RolloutRecord)}
    unknown = sorted(set(fields) - names)
    if unknown:
        raise ValueError(f"not record fields: {unknown}")
    return fields


def write_policy_meta(label_dir: Path, cfg: DictConfig) -> None:
    """`<label>/<policy>/policy.json`: the policy's row placement, for tables made before records say it."""
    p = cfg.policy
    meta = dict(name=p.name, display_name=p.display_name, family=p.family, order=p.order,
                preset=p.get("preset"), tasks=list(p.tasks) if p.tasks is not None else None,
                reuses=dict(p.reuses) if p.get("reuses") else None)
    path = label_dir / p.name / "policy.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{id(meta)}.tmp")
    tmp.write_text(json.dumps(meta, indent=2) + "\n")
    tmp.replace(path)
