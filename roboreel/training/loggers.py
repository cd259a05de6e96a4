"""Where training metrics and evaluation runs go (`conf/logger/*.yaml`, the same for train.py and run.py).

`JsonlLogger` (``logger=none``) writes ``metrics.jsonl`` in a training run's own folder and
nothing anywhere else; for an evaluation run it logs nothing beyond the run file.
`WandbLogger` (``logger=wandb``, offline unless ``WANDB_MODE`` says otherwise) does the
same and also logs to Weights & Biases, its files under the run's folder: a training run's
steps, or one wandb run per evaluation run (`log_run`, called once by the session).

A logger has two entries, one per app: ``start`` / ``log`` / ``finish`` (train.py) and
``log_run`` (run.py). `read_offline_run` reads an offline wandb run back.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

METRICS = "metrics.jsonl"
RECORD_COLUMNS = ("run", "rollout", "bank_entry", "demo_id", "demo_task", "demo_mode", "success", "success_once",
                  "shown_task_success", "steps", "seconds", "failure_reason", "error", "latency_ms", "progress", "policy_info",
                  "action_sha256", "final_state_sha256", "executor", "config_hash")


class JsonlLogger:
    """One JSON line per logged step in ``<out_dir>/metrics.jsonl`` (appended: a resumed run goes on)."""

    def __init__(self, out_dir: str | Path):
        self.path = Path(out_dir) / METRICS
        self.path.parent.mkdir(parents=True, exist_ok=True)

    def start(self, config: dict, resume_step: int) -> None:
        """Before the first step (`resume_step` > 0 when resuming)."""

    def log(self, step: int, metrics: dict) -> None:
        with open(self.path, "a") as f:
            f.write(json.dumps({"step": step, **{k: float(v) for k, v in metrics.items()}}) + "\n")

    def finish(self) -> None:
        """After the last step."""

    def log_run(self, config: dict, records: Sequence, success_rate: float, videos: Sequence[Path],
                group: str, name: str, run_id: str | None = None) -> None:
        """An evaluation run, once it ends: nothing here, its run file is its log."""


class WandbLogger(JsonlLogger):
    """`JsonlLogger` plus a wandb run (its files under the run's folder, ``<out_dir>/wandb``).

    Training: one wandb run named `name`. Evaluation (`log_run`): one wandb run per
    evaluation run, named by the session (``<label>/<policy>/<task>/run<K>``), grouped by its cell.
    """

    def __init__(self, out_dir: str | Path, project: str = "roboreel", mode: str = "offline",
                 entity: str | None = None, name: str | None = None):
        super().__init__(out_dir)
        self.project, self.mode, self.entity, self.name = project, mode, entity, name
        self.run = None

    def start(self, config: dict, resume_step: int) -> None:
        import wandb

        self.run = wandb.init(project=self.project, entity=self.entity, name=self.name, mode=self.mode,
                              dir=str(self.path.parent), config=config, resume="allow")

    def log(self, step: int, metrics: dict) -> None:
        super().log(step, metrics)
        if self.run is not None:
            self.run.log(dict(metrics), step=step)

    def finish(self) -> None:
        if self.run is not None:
            self.run.finish()

    def log_run(self, config: dict, records: Sequence, success_rate: float, videos: Sequence[Path],
                group: str, name: str, run_id: str | None = None) -> None:
        """One wandb run: the resolved config, the success rate in the summary, the records as a
        table (`RECORD_COLUMNS`; dicts as JSON text) and the saved rollout videos. `run_id`
        (stable per evaluation run) makes a re-run resume that wandb run, not start another."""
        import wandb

        run = wandb.init(project=self.project, entity=self.entity, name=name, group=group, job_type="eval",
                         mode=self.mode, dir=str(self.path.parent), config=config, id=run_id,
                         resume="allow" if run_id else None)
        try:
            run.summary.update(dict(success_rate=success_rate, rollouts=len(records),
                                    successes=sum(bool(r.success) for r in records)))
            rows = [[_cell(getattr(r, c)) for c in RECORD_COLUMNS] for r in records]
            media = {f"videos/{Path(v).stem.split('_')[0]}": wandb.Video(str(v), caption=Path(v).stem, format="mp4")
                     for v in videos}
            run.log({"records": wandb.Table(columns=list(RECORD_COLUMNS), data=rows, allow_mixed_types=True), **media})
        finally:
            run.finish()


def _cell(value):
    """A record field as a table cell: dicts as JSON text (a table column holds one type)."""
    return json.dumps(value, sort_keys=True) if isinstance(value, dict) else value


def read_metrics(out_dir: str | Path) -> list[dict]:
    """The logged metrics, one dict per step; for a step logged twice (a resumed run) the last."""
    path = Path(out_dir) / METRICS
    rows: dict[int, dict] = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            if line.strip():
                row = json.loads(line)
                rows[row["step"]] = row
    return [rows[k] for k in sorted(rows)]


def plot_loss(out_dir: str | Path, keys=("loss",)) -> Path | None:
    """``<out_dir>/loss.png``: the logged losses against the step."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_metrics(out_dir)
    if not rows:
        return None
    fig, ax = plt.subplots(figsize=(6, 3.5))
    names = [k for k in rows[-1] if k != "step" and (k in keys or k.startswith("loss_"))]
    for k in names:
        ax.plot([r["step"] for r in rows if k in r], [r[k] for r in rows if k in r], label=k, lw=1)
    ax.set_xlabel("step"), ax.set_ylabel("loss"), ax.set_yscale("log"), ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(out_dir) / "loss.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# wandb's transaction log (``run-<id>.wandb``): LevelDB's log framing, 32 KiB blocks, each entry
# a serialized `wandb_internal_pb2.Record`. wandb 0.31 reads it only in its Go core (the Python
# reader, ``wandb.sdk.internal.datastore``, is gone), so the framing is read here and every
# entry is decoded by wandb's own protobuf class.
_BLOCK, _HEADER, _FULL, _LAST = 32768, 7, 1, 4


def _log_entries(data: bytes):
    """The payloads of a ``.wandb`` file, checked against their CRC-32 (seeded with the entry type, as wandb writes)."""
    import struct
    import zlib

    if len(data) < _HEADER:  # a log just created
        return
    ident, _, version = struct.unpack("<4sHB", data[:_HEADER])
    if ident != b":W&B" or version != 0:
        raise ValueError(f"not a wandb transaction log (header {data[:_HEADER]!r})")
    off, parts = _HEADER, b""
    while off + _HEADER <= len(data):
        left = _BLOCK - off % _BLOCK
        crc, n, kind = struct.unpack("<IHB", data[off:off + _HEADER]) if left >= _HEADER else (0, 0, 0)
        if kind == 0:  # the zero padding at a block's end
            off += left
            continue
        payload = data[off + _HEADER:off + _HEADER + n]
        if len(payload) < n:  # the tail of a log still being written
            return
        if zlib.crc32(payload, zlib.crc32(bytes([kind]))) & 0xFFFFFFFF != crc:
            raise ValueError(f"corrupt entry at byte {off} of the wandb log")
        off, parts = off + _HEADER + n, parts + payload
        if kind in (_FULL, _LAST):
            yield parts
            parts = b""


def _set(tree: dict, item) -> None:
    keys = list(item.nested_key) or [item.key]
    for k in keys[:-1]:
        tree = tree.setdefault(k, {})
    tree[keys[-1]] = json.loads(item.value_json)


def read_offline_run(run_dir: str | Path, timeout_s: float = 30.0) -> dict:
    """An offline wandb run read back from its transaction log, with wandb's `Record` protobuf.

    A finished run's log ends with its exit record, which wandb's core process may still be
    writing for a moment after `run.finish()` returns: the log is read again until it is
    there, for up to `timeout_s` (then what is there is returned: a run still going).

    Args:
        run_dir: the run's folder (``.../wandb/offline-run-<time>-<id>``) holding ``run-<id>.wandb``.
        timeout_s: how long to wait for the exit record.

    Returns:
        {"name", "group", "job_type", "config", "summary", "history" (one dict a step),
        "files" (paths under the run's ``files/``)}; nested keys as nested dicts.
    """
    import time

    from wandb.proto import wandb_internal_pb2

    (log_file,) = Path(run_dir).glob("run-*.wandb")
    deadline = time.monotonic() + timeout_s
    while True:
        records = []
        for payload in _log_entries(log_file.read_bytes()):
            records.append(wandb_internal_pb2.Record())
            records[-1].ParseFromString(payload)
        kinds = [r.WhichOneof("record_type") for r in records]
        if "exit" in kinds or time.monotonic() > deadline:
            return _fold(records, kinds)
        time.sleep(0.1)


def _fold(records: list, kinds: list[str]) -> dict:
    """The run's name, config, summary, history and files from its records, in order."""
    out: dict = dict(name=None, group=None, job_type=None, config={}, summary={}, history=[], files=[])
    for rec, kind in zip(records, kinds, strict=True):
        if kind == "run":
            out.update(name=rec.run.display_name, group=rec.run.run_group, job_type=rec.run.job_type)
            for item in rec.run.config.update:
                _set(out["config"], item)
        elif kind == "config":
            for item in rec.config.update:
                _set(out["config"], item)
        elif kind == "summary":
            for item in rec.summary.update:
                _set(out["summary"], item)
        elif kind == "history":
            step: dict = {}
            for item in rec.history.item:
                _set(step, item)
            out["history"].append(step)
        elif kind == "files":
            out["files"] += [f.path for f in rec.files.files]
    return out
