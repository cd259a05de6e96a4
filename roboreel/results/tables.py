"""The table frame: one row per (label, policy, task) cell, written as ``table.csv``.

A table is named by its suite; a label ``<suite>-<setting>`` (``PD-clean``,
``PD-distract``) is one setting of the suite's table, and every other label is a table
of its own. Cells are ``evaluated`` (records exist), ``not_applicable`` (the policy's
``tasks`` excludes the task and there are no records) or ``missing`` (no records yet).

A cell is complete only with exactly its expected runs, each holding its expected
rollouts (``incomplete`` says why not). Every non-reference cell is compared with the
random row of its label rollout by rollout (the same bank entries): ``p_vs_random`` is the
one-sided exact McNemar p-value and ``above_chance`` whether it is below 5 %. Where the
label has a shuffled-demo twin (``ND`` and ``ND-shuffled``), each learned cell is tested
against its own shuffled cell the same way (``p_vs_shuffled``, ``above_shuffled``): a row
not above it has not been shown to learn from the video (each task has its own scene). Where
the records say whether each rollout did the task its video showed (``shown_task_success``),
the cell's ``shown_task_success`` column, beside ``mean``, is the percent that did. The frame
refuses what it cannot vouch for (``RecordError``): one cell's records made with
different config hashes or on different simulation backends, and a policy folder with no
metadata saying its family.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from roboreel.protocol.identity import LABEL_MODIFIERS
from roboreel.results.frame import RUN_FILE_PATTERN, RecordError
from roboreel.results.metadata import (
    FAMILIES,
    PolicyMeta,
    plain_text,
    read_policy_meta,
    task_header_lines,
)
from roboreel.results.stats import PAPER_ROLLOUTS, cell_stats, format_mean_sem, paired_test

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
    "expected_rollouts",
    "complete",
    "incomplete",
    "p_vs_random",
    "above_chance",
    "p_vs_shuffled",
    "above_shuffled",
    "n_stand_in",
    "robot_visuals",
    "criterion",
    "demo_mode",
    "preset",
    "weights",
    "reused_from",
    "not_run",
)
# The percent of a cell's rollouts that did the task their video showed (`RolloutRecord.shown_task_success`,
# over the rollouts it could be judged on): a column beside `mean` only in a table whose records carry it,
# so the tables of older records keep their columns.
SHOWN = "shown_task_success"
CHANCE_POLICY, ALPHA = "random", 0.05
SHUFFLED = "-shuffled"  # the label of a run's shuffled-demo ablation: ND -> ND-shuffled


def split_label(label: str) -> tuple[str, str]:
    """Split a label into (table name, setting): ``PD-clean-strict`` -> ``("PD-strict", "clean")``.

    The modifiers (criterion, demo mode) name a table of their own: ``ND-strict`` is never
    one table with ``ND``.
    """
    suite, *rest = label.split("-")
    table = "-".join([suite, *(w for w in rest if w in LABEL_MODIFIERS)])
    return table, "-".join(w for w in rest if w not in LABEL_MODIFIERS)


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


def _check_cell(cell: pd.DataFrame) -> None:
    """Refuse a cell whose records are not one experiment."""
    for column, what in (("config_hash", "config hashes"), ("sim_backend", "simulation backends")):
        values = sorted({v for v in cell[column] if v is not None})
        if len(values) > 1:
            files = sorted(set(cell["file"]))
            raise RecordError(f"{files[0].rsplit('/', 1)[0]}: runs made with different {what} ({', '.join(values)}) "
                              f"in one cell ({', '.join(f.rsplit('/', 1)[1] for f in files)}); rerun the odd ones "
                              "with the cell's config, or move them to another results folder")


def _joined_values(cell: pd.DataFrame, column: str) -> str | None:
    """The distinct values of `column` over a cell's rollouts, joined (None when it has none)."""
    values = sorted({str(v) for v in cell[column] if v is not None})
    return ",".join(values) if values else None


def _cell_row(
    label: str, meta: PolicyMeta, task: str, cell: pd.DataFrame, expected_runs: int, expected_rollouts: int
) -> dict:
    _check_cell(cell)
    stats = cell_stats(cell, expected_runs, expected_rollouts)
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
    row.update(n_errors=stats.n_errors, n_runs=stats.n_runs, expected_runs=expected_runs,
               expected_rollouts=expected_rollouts)  # `complete` is against both
    row["complete"] = stats.complete
    row["incomplete"] = stats.incomplete if not cell.empty else ""
    row["n_stand_in"] = int(cell["demo_stand_in"].map(lambda v: v is True).sum())
    row["robot_visuals"] = ",".join(visuals)
    row["preset"] = _joined_values(cell, "preset")
    row["weights"] = _joined_values(cell, "weights")
    row["criterion"], row["demo_mode"] = _joined_values(cell, "criterion"), _joined_values(cell, "demo_mode")
    row["reused_from"] = _joined_values(cell, "reused_from") if "reused_from" in cell else None
    row.update(_shown_rate(cell))
    return row


def _shown_rate(cell: pd.DataFrame) -> dict:
    """{SHOWN: percent} of the cell's rollouts shown another task's video and judged on it, or {} where
    none was (a paired rollout's shown task is its own: the rate would repeat the success column)."""
    if SHOWN not in cell or "demo_mode" not in cell:
        return {}
    other = cell["demo_mode"] == "shuffled"  # a shuffled rollout is shown another task's video
    judged = [bool(v) for v in cell.loc[other, SHOWN] if v is not None and not pd.isna(v)]
    return {SHOWN: 100.0 * sum(judged) / len(judged)} if judged else {}


def _versus(row: dict, cell: pd.DataFrame, other: pd.DataFrame, expected_runs: int, p_key: str, above_key: str) -> dict:
    """The cell against another cell on the same starts (the random row's, or its own shuffled-demo
    run's): the one-sided exact p-value and whether it is below 5 %. Reference rows are not tested."""
    if row["family"] == "reference" or cell.empty or other.empty:
        return {p_key: math.nan, above_key: None}
    test = paired_test(cell[cell["run"] < expected_runs], other[other["run"] < expected_runs])
    return {p_key: test.p_value, above_key: bool(test.p_value < ALPHA)}


def _order_columns(frame: pd.DataFrame, expected_runs: int) -> pd.DataFrame:
    runs = {int(c[3:]) for c in frame.columns if c.startswith("run") and c[3:].isdigit()}
    run_columns = [f"run{k}" for k in sorted(runs | set(range(expected_runs)))]
    head = ["label", "setting", "policy", "display_name", "family", "order", "task"]
    stats = list(STAT_COLUMNS)
    if SHOWN in frame.columns:
        stats.insert(stats.index("mean") + 1, SHOWN)
    columns = [*head, "task_display", "status", *run_columns, *stats]
    return frame.reindex(columns=columns)


def build_table_frame(
    results_dir: str | Path,
    records: pd.DataFrame,
    labels: Sequence[str],
    expected_runs: int,
    conf_dirs: Sequence[Path],
    expected_rollouts: int = PAPER_ROLLOUTS,
) -> pd.DataFrame:
    """Build one table's frame: a row per (label, policy, task), sorted for display.

    Args:
        results_dir: the results folder (for ``policy.json`` files and empty folders).
        records: rollout records (from ``read_records``); rows of other labels are ignored.
        labels: the table's labels (one, or the settings of one suite).
        expected_runs: the protocol's number of runs.
        conf_dirs: config folders for policy and task YAML.
        expected_rollouts: the rollouts each run must hold (20; fewer for a smoke table).

    Returns:
        The frame, with the columns written to ``table.csv``.
    """
    results_dir = Path(results_dir)
    ablations = records[records["label"].isin([label + SHUFFLED for label in labels])]
    records = with_reused_cells(records, results_dir, labels, conf_dirs)
    records = records[records["label"].isin(labels)]
    tasks = _task_names(results_dir, labels, records)
    not_run = _not_run(results_dir, labels)
    headers = {t: "\\\\".join(task_header_lines(t, conf_dirs)) for t in tasks}
    rows = []
    for label in labels:
        in_label = records[records["label"] == label]
        chance = in_label[in_label["policy"] == CHANCE_POLICY]
        twin = ablations[ablations["label"] == label + SHUFFLED]
        for name in _policy_names(results_dir / label, in_label):
            of_policy, shuffled = in_label[in_label["policy"] == name], twin[twin["policy"] == name]
            source = _joined_values(of_policy, "reused_from") if "reused_from" in of_policy else None
            meta = _policy_meta(results_dir / (source or label), name, conf_dirs, of_policy)
            for task in tasks:
                cell = of_policy[of_policy["task"] == task]
                row = _cell_row(label, meta, task, cell, expected_runs, expected_rollouts)
                row["not_run"] = not_run.get((label, name, task))
                rows.append({**row, **_versus(row, cell, chance[chance["task"] == task], expected_runs,
                                              "p_vs_random", "above_chance"),
                             **_versus(row, cell, shuffled[shuffled["task"] == task], expected_runs,
                                       "p_vs_shuffled", "above_shuffled")})
    frame = pd.DataFrame(rows)
    if frame.empty:
        return _order_columns(frame, expected_runs)
    frame["task_display"] = frame["task"].map(headers)
    frame["rank"] = frame["family"].map(family_rank)
    frame = frame.sort_values(["label", "rank", "order", "policy", "task"], na_position="last")
    return _order_columns(frame.drop(columns="rank"), expected_runs).reset_index(drop=True)


def _not_run(results_dir: Path, labels: Sequence[str]) -> dict[tuple[str, str, str], str]:
    """(label, policy, task) -> why jobs of the cell failed (`run<K>.failed.json`), runs named."""
    from roboreel.protocol.failures import read_failures

    reasons: dict[tuple[str, str, str], dict[str, list[int]]] = {}
    for f in read_failures(results_dir, labels):
        reasons.setdefault((f.label, f.policy, f.task), {}).setdefault(f.reason, []).append(f.run)
    return {cell: "; ".join(f"run {','.join(map(str, sorted(runs)))}: {reason}" for reason, runs in by_reason.items())
            for cell, by_reason in reasons.items()}


def with_reused_cells(records: pd.DataFrame, results_dir: Path, labels: Sequence[str], conf_dirs) -> pd.DataFrame:
    """`records` plus, for a label, the records another label holds for a policy that reuses them.

    A policy that trains on nothing runs the same experiment in two suites (SeeDo: ED is WD:
    distracted scenes, distracted videos); its metadata says so (`reuses: {ED: WD}`), and its
    source records stand for its cells, marked `reused_from` (the table footnotes it). A
    policy with records of its own in the label keeps them.
    """
    out = [records.assign(reused_from=None)]
    for label in labels:
        for (source, name), rows in records.groupby(["label", "policy"]):
            if source == label or ((records["label"] == label) & (records["policy"] == name)).any():
                continue
            if (read_policy_meta(results_dir / source, name, conf_dirs).reuses or {}).get(label) == source:
                out.append(rows.assign(label=label, reused_from=source))
    return pd.concat(out, ignore_index=True) if len(out) > 1 else out[0]


def _policy_meta(label_dir: Path, name: str, conf_dirs, of_policy: pd.DataFrame) -> PolicyMeta:
    """The row's metadata; a policy whose family nothing states is refused, not guessed."""
    meta = _with_record_placement(read_policy_meta(label_dir, name, conf_dirs), of_policy)
    if meta.family_source is None and of_policy["family"].dropna().empty:
        raise RecordError(f"{label_dir / name}: no policy metadata says this policy's family (no policy.json, "
                          f"no conf/policy/{name}.yaml, no family in its records); the runner writes policy.json, "
                          "or add one: {\"name\": ..., \"family\": \"implicit\", \"display_name\": ...}")
    return meta


def _with_record_placement(meta, of_policy: pd.DataFrame):
    """The records' own family and order (they travel with every record) win over metadata files."""
    import dataclasses

    for column in ("family", "order"):
        values = of_policy[column].dropna().unique() if column in of_policy else []
        if len(values) == 1:
            meta = dataclasses.replace(meta, **{column: values[0] if column == "family" else float(values[0])})
    return meta


def failed_test(row: pd.Series, column: str) -> bool:
    """Whether the row's test in `column` (``above_chance``, ``above_shuffled``) ran and failed: False,
    as Python's or numpy's bool (a column where every row was tested is bool-typed); None or NaN
    is a test not made."""
    value = row.get(column)
    return isinstance(value, bool | np.bool_) and not value


def cell_text(row: pd.Series) -> str:
    """A cell for the console: ``"98.3 ± 1.7"``, ``"N/A"`` or ``"--"``, with † and ‡ marks."""
    if row["status"] == STATUS_NA:
        return "N/A"
    if row["status"] == STATUS_MISSING:
        return "--"
    text = format_mean_sem(row["mean"], row["sem"])
    text += "" if row["complete"] else " †"
    text += " ‡" if row["n_errors"] else ""
    text += " §" if failed_test(row, "above_chance") else ""
    text += " ¶" if failed_test(row, "above_shuffled") else ""
    shown = row.get(SHOWN)
    return text if shown is None or pd.isna(shown) else f"{text} [shown {shown:.1f}]"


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
    evaluated = frame[frame["status"] == STATUS_EVALUATED]
    for _, row in evaluated[~evaluated["complete"].astype(bool)].iterrows():
        lines.append(f"† incomplete: {row['display_name']} {row['task']}: {row['incomplete']}")
    if (evaluated["above_chance"] == False).any():  # noqa: E712  (None: not tested)
        lines.append("§ not above the random policy on the same bank entries (one-sided exact McNemar, p >= 0.05)")
    if (evaluated["above_shuffled"] == False).any():  # noqa: E712
        lines.append("¶ not above its own shuffled-demo run on the same bank entries (the same test): "
                     "not shown to learn from the video")
    if SHOWN in frame and frame[SHOWN].notna().any():
        lines.append("[shown X]: X % of the rollouts shown another task's video did that task (its success under "
                     "the run's criterion, on the final state), over those the scene could judge")
    for _, row in frame[frame["not_run"].notna()].iterrows():
        lines.append(f"-- not run: {row['display_name']} {row['task']}: {row['not_run']}")
    if frame["n_errors"].fillna(0).sum():
        lines.append(f"‡ {int(frame['n_errors'].sum())} errored rollouts, counted as failures "
                     "(once the cause is fixed, eval.retry_errors=true runs them again)")
    return "\n".join(lines)
