"""The table frame: one row per (label, policy, task) cell, written as ``table.csv``.

A table is named by its suite; a label ``<suite>-<setting>`` (``PD-clean``,
``PD-distract``) is one setting of the suite's table, and every other label is a table
of its own. Cells are ``evaluated`` (records exist), ``not_applicable`` (the policy's
``tasks`` excludes the task and there are no records) or ``missing`` (no records yet).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import pandas as pd

from roboreel.results.metadata import (
    FAMILIES,
    PolicyMeta,
    plain_text,
    read_policy_meta,
    task_header_lines,
)
from roboreel.results.records import RUN_FILE_PATTERN
from roboreel.results.stats import cell_stats, format_mean_sem

STATUS_EVALUATED, STATUS_NA, STATUS_MISSING = "evaluated", "not_applicable", "missing"
STAT_COLUMNS = (
    "mean",
    "sem",
    "wilson_low",
    "wilson_high",
    "n_rollouts",
    "n_success",
    "n_errors",
    "n_runs",
    "expected_runs",
    "complete",
    "n_stand_in",
    "robot_visuals",
)


def split_label(label: str) -> tuple[str, str]:
    """Split a suite label into (table name, setting): ``PD-clean`` -> ``("PD", "clean")``."""
    table, _, setting = label.partition("-")
    return table, setting


def family_rank(family: str) -> int:
    """Row-group position: explicit, implicit, pose defined, unknown families, reference."""
    if family == "reference":
        return len(FAMILIES) + 1
    return FAMILIES.index(family) if family in FAMILIES else len(FAMILIES)


def find_labels(results_dir: Path) -> list[str]:
    """Suite label folders: those holding ``<policy>/<task>/run<K>.jsonl`` or ``<policy>/policy.json``."""
    labels = []
    for folder in sorted(p for p in Path(results_dir).iterdir() if p.is_dir()):
        runs = (f for f in folder.glob("*/*/run*.jsonl") if RUN_FILE_PATTERN.search(f.name))
        if next(runs, None) is not None or next(folder.glob("*/policy.json"), None):
            labels.append(folder.name)
    return labels


def group_labels(found: Iterable[str], wanted: Iterable[str] | None = None) -> dict[str, list[str]]:
    """Group labels into tables; a wanted label or table name brings its whole table.

    Args:
        found: labels present on disk.
        wanted: labels or table names to aggregate; ``None`` for all.

    Returns:
        Table name -> its labels (sorted), in table-name order.
    """
    wanted_tables = None if wanted is None else {split_label(w)[0] for w in wanted}
    groups: dict[str, list[str]] = {}
    for label in sorted(found):
        table = split_label(label)[0]
        if wanted_tables is None or table in wanted_tables:
            groups.setdefault(table, []).append(label)
    return dict(sorted(groups.items()))


def _policy_names(label_dir: Path, records: pd.DataFrame) -> list[str]:
    folders = {p.name for p in label_dir.iterdir() if p.is_dir()} if label_dir.is_dir() else set()
    return sorted(folders | set(records["policy"]))


def _task_names(results_dir: Path, labels: Sequence[str], records: pd.DataFrame) -> list[str]:
    folders = {
        p.name for label in labels for p in (Path(results_dir) / label).glob("*/*") if p.is_dir()
    }
    # Alphabetical ids are the paper's column order.
    return sorted(folders | set(records["task"]))


def _cell_status(meta: PolicyMeta, task: str, cell: pd.DataFrame) -> str:
    if not cell.empty:
        return STATUS_EVALUATED
    if meta.tasks is not None and task not in meta.tasks:
        return STATUS_NA
    return STATUS_MISSING


def _cell_row(
    label: str, meta: PolicyMeta, task: str, cell: pd.DataFrame, expected_runs: int
) -> dict:
    stats = cell_stats(cell, expected_runs)
    visuals = sorted({v for v in cell["robot_visuals"] if v is not None})
    row = {
        "label": label,
        "setting": split_label(label)[1],
        "policy": meta.name,
        "display_name": meta.display_name,
        "family": meta.family,
        "order": meta.order if meta.order is not None else math.nan,
        "task": task,
        "status": _cell_status(meta, task, cell),
        **{f"run{k}": rate for k, rate in stats.run_rates.items()},
    }
    for name in ("mean", "sem", "wilson_low", "wilson_high", "n_rollouts", "n_success"):
        row[name] = getattr(stats, name)
    row.update(n_errors=stats.n_errors, n_runs=stats.n_runs, expected_runs=expected_runs)
    row["complete"] = stats.complete
    row["n_stand_in"] = int(cell["demo_stand_in"].map(lambda v: v is True).sum())
    row["robot_visuals"] = ",".join(visuals)
    return row


def _order_columns(frame: pd.DataFrame, expected_runs: int) -> pd.DataFrame:
    runs = {int(c[3:]) for c in frame.columns if c.startswith("run") and c[3:].isdigit()}
    run_columns = [f"run{k}" for k in sorted(runs | set(range(expected_runs)))]
    head = ["label", "setting", "policy", "display_name", "family", "order", "task"]
    columns = [*head, "task_display", "status", *run_columns, *STAT_COLUMNS]
    return frame.reindex(columns=columns)


def build_table_frame(
    results_dir: str | Path,
    records: pd.DataFrame,
    labels: Sequence[str],
    expected_runs: int,
    conf_dirs: Sequence[Path],
) -> pd.DataFrame:
    """Build one table's frame: a row per (label, policy, task), sorted for display.

    Args:
        results_dir: the results folder (for ``policy.json`` files and empty folders).
        records: rollout records (from ``read_records``); rows of other labels are ignored.
        labels: the table's labels (one, or the settings of one suite).
        expected_runs: the protocol's number of runs.
        conf_dirs: config folders for policy and task YAML.

    Returns:
        The frame, with the columns written to ``table.csv``.
    """
    results_dir = Path(results_dir)
    records = records[records["label"].isin(labels)]
    tasks = _task_names(results_dir, labels, records)
    headers = {t: "\\\\".join(task_header_lines(t, conf_dirs)) for t in tasks}
    rows = []
    for label in labels:
        in_label = records[records["label"] == label]
        for name in _policy_names(results_dir / label, in_label):
            of_policy = in_label[in_label["policy"] == name]
            meta = _with_record_placement(read_policy_meta(results_dir / label, name, conf_dirs), of_policy)
            for task in tasks:
                cell = of_policy[of_policy["task"] == task]
                rows.append(_cell_row(label, meta, task, cell, expected_runs))
    frame = pd.DataFrame(rows)
    if frame.empty:
        return _order_columns(frame, expected_runs)
    frame["task_display"] = frame["task"].map(headers)
    frame["rank"] = frame["family"].map(family_rank)
    frame = frame.sort_values(["label", "rank", "order", "policy", "task"], na_position="last")
    return _order_columns(frame.drop(columns="rank"), expected_runs).reset_index(drop=True)


def _with_record_placement(meta, of_policy: pd.DataFrame):
    """The records' own family and order (they travel with every record) win over metadata files."""
    import dataclasses

    for column in ("family", "order"):
        values = of_policy[column].dropna().unique() if column in of_policy else []
        if len(values) == 1:
            meta = dataclasses.replace(meta, **{column: values[0] if column == "family" else float(values[0])})
    return meta


def cell_text(row: pd.Series) -> str:
    """A cell for the console: ``"98.3 ± 1.7"``, ``"N/A"`` or ``"--"``, with † and ‡ marks."""
    if row["status"] == STATUS_NA:
        return "N/A"
    if row["status"] == STATUS_MISSING:
        return "--"
    text = format_mean_sem(row["mean"], row["sem"])
    text += "" if row["complete"] else " †"
    return text + (" ‡" if row["n_errors"] else "")


def _column_names(frame: pd.DataFrame) -> pd.Series:
    names = frame["display_name"].map(plain_text)
    # Two policies may share a display name; the id keeps their columns apart.
    clashes = names.groupby(names).transform(lambda s: frame.loc[s.index, "policy"].nunique() > 1)
    names = names.where(~clashes, names + " (" + frame["policy"] + ")")
    setting = frame["setting"].fillna("").astype(str)
    return names.where(setting == "", names + " [" + setting + "]")


def format_table_text(df: pd.DataFrame) -> str:
    """A readable text table of a table frame: a row per task, a column per policy.

    Args:
        df: a frame from ``aggregate_results`` / ``build_table_frame``.

    Returns:
        The table as text, followed by a legend for the marks it uses.
    """
    if df.empty:
        return "(no cells)"
    frame = df.copy()
    frame["Task"] = frame["task_display"].str.replace("\\\\", " ", regex=False)
    frame["column"] = _column_names(frame)
    frame["text"] = frame.apply(cell_text, axis=1)
    columns = list(dict.fromkeys(frame["column"]))  # the frame's display order
    table = frame.pivot(index=["task", "Task"], columns="column", values="text")
    table = table.reindex(columns=columns).droplevel("task")
    table.columns.name = None
    lines = [table.to_string()]
    if not frame.loc[frame["status"] == STATUS_EVALUATED, "complete"].all():
        runs = int(frame["expected_runs"].iloc[0])
        lines.append(f"† incomplete: fewer than {runs} runs")
    if frame["n_errors"].fillna(0).sum():
        lines.append(f"‡ {int(frame['n_errors'].sum())} errored rollouts, counted as failures")
    return "\n".join(lines)
