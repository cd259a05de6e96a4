"""Reading rollout records: ``<results_dir>/<label>/<policy>/<task>/run<K>.jsonl``.

One JSON object per line, one line per finished rollout, each a
``roboreel.protocol.records.RolloutRecord``: the reader parses every line through it (so
the writer and the reader share one schema; fields older records lack take the type's
defaults) and keeps the columns a table needs, the row's family and order among them. The
folders decide a record's cell (label, policy, task), since the policy metadata and the
tables are found by folder; a file whose records name another suite, policy or task is
counted where it lies, with a ``RecordWarning``. ``run`` falls back to the file name.
A line that is not valid JSON (a job killed mid-write leaves a truncated last line) is
skipped with a ``RecordWarning``. What the reader cannot vouch for is refused with a
``RecordError`` naming the file: a ``success`` that is not a boolean (or a
``shown_task_success`` neither boolean nor null), two lines for one
``(run, rollout)`` of a cell (the writer never writes a rollout twice: a resumed job
appends only missing ones, ``overwrite=true`` moves the old file aside, and
``eval.retry_errors=true`` moves an errored rollout's line aside before running it again).
"""

from __future__ import annotations

import json
import re
import warnings
from collections.abc import Iterable
from pathlib import Path

import pandas as pd

from roboreel.protocol.records import RolloutRecord

RECORD_COLUMNS = (
    "label",
    "policy",
    "task",
    "run",
    "rollout",
    "success",
    "shown_task_success",
    "failure_reason",
    "demo_stand_in",
    "robot_visuals",
    "family",
    "order",
    "preset",
    "weights",
    "criterion",
    "demo_mode",
    "config_hash",
    "sim_backend",
    "file",
    "line",
)
RUN_FILE_PATTERN = re.compile(r"run(\d+)\.jsonl$")


class RecordWarning(UserWarning):
    """A record line was skipped (truncated or not JSON)."""


class RecordError(ValueError):
    """Records a table cannot vouch for; the message names the file and the fix."""


def record_files(results_dir: Path, labels: Iterable[str] | None = None) -> list[Path]:
    """All ``run<K>.jsonl`` files under a results folder, sorted.

    Args:
        results_dir: the results folder.
        labels: suite label folders to read; ``None`` reads all.

    Returns:
        The files, in a stable order (so "keep the last duplicate" is reproducible).
    """
    wanted = None if labels is None else set(labels)
    files = [
        path
        for path in Path(results_dir).glob("*/*/*/run*.jsonl")
        if RUN_FILE_PATTERN.search(path.name) and (wanted is None or path.parts[-4] in wanted)
    ]
    return sorted(files, key=lambda p: (p.parts[-4:-1], int(RUN_FILE_PATTERN.search(p.name)[1])))


def _parse_lines(path: Path) -> list[tuple[int, dict]]:
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    parsed = []
    for number, text in enumerate(lines, start=1):
        if not text.strip():
            continue
        try:
            record = json.loads(text)
        except json.JSONDecodeError:
            where = "truncated last line" if number == len(lines) else "line that is not JSON"
            warnings.warn(f"{path}:{number}: skipping {where}", RecordWarning, stacklevel=4)
            continue
        if not isinstance(record, dict):
            warnings.warn(f"{path}:{number}: skipping non-object line", RecordWarning, stacklevel=4)
            continue
        parsed.append((number, record))
    return parsed


def _check_verdicts(record: dict, path: Path, number: int) -> None:
    """Refuse a record whose `success` is not a bool, or whose `shown_task_success` is neither a bool nor null."""
    if "success" not in record:
        raise RecordError(f"{path}:{number}: record has no 'success' key")
    for key, allowed in (("success", "true or false"), ("shown_task_success", "true, false or null")):
        value = record.get(key)
        if not isinstance(value, bool) and (key == "success" or value is not None):
            raise RecordError(f"{path}:{number}: '{key}' is {value!r}, not {allowed}; "
                              "fix or remove this line (only the simulator's verdict is counted)")


def _record_row(record: dict, path: Path, number: int) -> dict:
    _check_verdicts(record, path, number)
    # Hand-made and pre-schema files may lack the plan's fields: the folder and the file
    # name give the cell and the run, a missing rollout stays unknown.
    label, policy, task = path.parts[-4:-1]
    run = record.get("run")
    filled = {"task": task, "suite": label, "policy": policy, "bank_entry": -1, **record,
              "run": int(run) if run is not None else int(RUN_FILE_PATTERN.search(path.name)[1]),
              "rollout": record.get("rollout", -1) if record.get("rollout") is not None else -1}
    try:
        rec = RolloutRecord.from_dict(filled)
    except (TypeError, ValueError) as err:
        raise RecordError(f"{path}:{number}: not a rollout record: {err}") from None
    versions = rec.versions if isinstance(rec.versions, dict) else {}
    return {
        "run": rec.run,
        "rollout": rec.rollout if rec.rollout >= 0 else None,
        "success": bool(rec.success),
        "shown_task_success": rec.shown_task_success,
        "failure_reason": rec.failure_reason,
        "demo_stand_in": rec.demo_stand_in,
        "robot_visuals": versions.get("robot_visuals"),
        "family": rec.family,
        "order": rec.order,
        "preset": rec.preset,
        "weights": _weights(versions),
        "criterion": rec.criterion,
        "demo_mode": rec.demo_mode,
        "config_hash": rec.config_hash,
        "sim_backend": rec.sim_backend,
        "line": number,
    }


def _weights(versions: dict) -> str | None:
    """A learned policy's weights as its records state them (start point, visual mismatch)."""
    if "policy_checkpoint_sha256" not in versions:
        return None
    text = str(versions.get("policy_weights", "random init"))
    if versions.get("policy_visual_mismatch"):
        text += f"; evaluated under other visuals than its data ({versions['policy_visual_mismatch']})"
    return text


def _read_file(path: Path) -> list[dict]:
    """A file's rows; the folders name the cell, and a record that disagrees is flagged."""
    label, policy, task = path.parts[-4:-1]
    where = {"suite": label, "policy": policy, "task": task}
    rows, disagreeing = [], set()
    for number, record in _parse_lines(path):
        disagreeing |= {k for k, v in where.items() if record.get(k) not in (None, v)}
        rows.append(
            {
                "label": label,
                "policy": policy,
                "task": task,
                "file": str(path),
                **_record_row(record, path, number),
            }
        )
    if disagreeing:
        warnings.warn(
            f"{path}: records name another {', '.join(sorted(disagreeing))} than "
            "their folders; counted where they lie",
            RecordWarning,
            stacklevel=3,
        )
    return rows


def _refuse_duplicates(frame: pd.DataFrame) -> None:
    # Only records that name their rollout can be recognised as repeats.
    keyed = frame[frame["rollout"].notna()]
    dup = keyed[keyed.duplicated(subset=["label", "policy", "task", "run", "rollout"], keep=False)]
    if not dup.empty:
        first = dup.iloc[0]
        lines = ", ".join(str(n) for n in dup[(dup["file"] == first["file"]) & (dup["rollout"] == first["rollout"])]["line"])
        raise RecordError(f"{first['file']}: rollout {first['rollout']} of run {first['run']} is recorded "
                          f"{len(dup[dup['rollout'] == first['rollout']])} times (lines {lines}); two jobs wrote one "
                          "run file, or lines were copied. Keep one line per rollout, or rerun with overwrite=true")


def read_records(results_dir: str | Path, labels: Iterable[str] | None = None) -> pd.DataFrame:
    """Read every rollout record under a results folder.

    Args:
        results_dir: the results folder (``<results_dir>/<label>/<policy>/<task>/run<K>.jsonl``).
        labels: suite label folders to read; ``None`` reads all.

    Returns:
        One row per rollout with the columns ``RECORD_COLUMNS``; ``rollout`` is a
        nullable integer, ``shown_task_success`` / ``failure_reason`` / ``demo_stand_in`` /
        ``robot_visuals`` are ``None`` where the record does not say.

    Raises:
        RecordError: a record without a boolean ``success``, or a rollout recorded twice.
    """
    rows = [row for path in record_files(Path(results_dir), labels) for row in _read_file(path)]
    frame = pd.DataFrame(rows, columns=list(RECORD_COLUMNS))
    frame = frame.astype({"run": "int64", "rollout": "Int64", "success": "bool", "line": "int64"})
    for column in ("shown_task_success", "failure_reason", "demo_stand_in", "robot_visuals", "family", "order", "preset", "weights", "criterion",
                   "demo_mode", "config_hash", "sim_backend"):
        frame[column] = frame[column].astype(object).where(frame[column].notna(), None)
    _refuse_duplicates(frame)
    return frame.reset_index(drop=True)
