"""A job of a sweep that could not run: its error, kept beside the run file it did not write.

One failed cell (a missing checkpoint, an unreachable server) must not cost a 1,800-job
sweep its table. A sweep (`sweep.keep_going`) therefore records a job's exception as
`<label>/<policy>/<task>/run<K>.failed.json` and goes on; the end-of-sweep callback writes
the table (the cell shows ``--``, footnoted with the reason and the fix), prints every
failure and exits non-zero when jobs of that sweep failed (a failure left by an earlier
sweep, of a cell this one did not run, is listed as such and does not fail it). A later
job that runs the cell removes the file.
"""

from __future__ import annotations

import json
import socket
import traceback
from dataclasses import asdict, dataclass
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

FAILED_SUFFIX = ".failed.json"


@dataclass(frozen=True)
class JobFailure:
    """Why one run of a cell was not run."""

    label: str
    policy: str
    task: str
    run: int
    error: str        # `Type: message`, its first line only (the table's footnote)
    traceback: str
    host: str

    @property
    def reason(self) -> str:
        return self.error.splitlines()[0] if self.error else "unknown error"


def failure_path(run_file: Path) -> Path:
    """`run<K>.failed.json` beside `run<K>.jsonl`."""
    return run_file.with_name(run_file.name.removesuffix(".jsonl") + FAILED_SUFFIX)


def keep_going(cfg: DictConfig) -> bool:
    """Whether this job belongs to a sweep that records a failed job and goes on."""
    return bool(OmegaConf.select(cfg, "sweep.keep_going", default=False))


def record_failure(run_file: Path, cfg: DictConfig, label: str, exc: BaseException) -> JobFailure:
    """Write the failure of the job that owns `run_file` (atomically) and return it."""
    failure = JobFailure(label=label, policy=str(cfg.policy.name), task=str(cfg.task.id), run=int(cfg.eval.run),
                         error=f"{type(exc).__name__}: {exc}",
                         traceback="".join(traceback.format_exception(exc, limit=-8)), host=socket.gethostname())
    path = failure_path(run_file)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(asdict(failure), indent=2) + "\n")
    tmp.replace(path)
    return failure


def clear_failure(run_file: Path) -> None:
    """The job ran: an earlier failure of it no longer describes the cell."""
    failure_path(run_file).unlink(missing_ok=True)


def failure_files(results_dir: str | Path, labels=None) -> list[Path]:
    """The job-failure files under a results folder (of `labels` only, when given)."""
    paths = sorted(Path(results_dir).glob(f"*/*/*/run*{FAILED_SUFFIX}"))
    return [p for p in paths if labels is None or p.parts[-4] in labels]


def read_failure(path: Path) -> JobFailure:
    try:
        return JobFailure(**json.loads(path.read_text()))
    except (ValueError, TypeError):  # a torn or foreign file: say so rather than hide the cell
        return JobFailure(path.parts[-4], path.parts[-3], path.parts[-2], -1, f"unreadable failure file {path}", "", "")


def read_failures(results_dir: str | Path, labels=None) -> list[JobFailure]:
    """Every recorded job failure under a results folder (of `labels` only, when given)."""
    return [read_failure(p) for p in failure_files(results_dir, labels)]


def failure_stamps(paths) -> dict[Path, tuple[int, int]]:
    """Each failure file's (inode, mtime in ns): a job that fails again replaces its file, so a
    stamp that changed over a sweep says the sweep wrote it (no clocks are compared: jobs may
    run on other hosts)."""
    out = {}
    for p in paths:
        try:
            st = p.stat()
        except FileNotFoundError:  # removed meanwhile by the job that ran the cell
            continue
        out[p] = (st.st_ino, st.st_mtime_ns)
    return out


__all__ = ["JobFailure", "clear_failure", "failure_files", "failure_path", "failure_stamps", "keep_going", "read_failure",
           "read_failures", "record_failure"]
