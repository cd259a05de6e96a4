"""Paired comparison of two policies on the same bank entries, per task and pooled.

`python -m roboreel.results compare <results_dir> A B`, where A and B are `LABEL/POLICY`
(`ND/vid2robot ND/random`, or a policy against its own demo ablation:
`ND/vid2robot ND-shuffled/vid2robot`). Rollouts are paired by (task, run, rollout), so by
bank entry; the test is McNemar's exact one-sided test that A succeeds more often
(`roboreel.results.stats.paired_test`).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from roboreel.results.frame import RecordError, read_records
from roboreel.results.stats import paired_test

COLUMNS = ("task", "pairs", "a_rate", "b_rate", "a_only", "b_only", "p_a_greater")


def _side(records: pd.DataFrame, spec: str, results_dir: Path, runs: int) -> pd.DataFrame:
    label, _, policy = spec.partition("/")
    if not label or not policy:
        raise ValueError(f"{spec!r}: name a side as LABEL/POLICY, e.g. ND/random or ND-shuffled/vid2robot")
    rows = records[(records["label"] == label) & (records["policy"] == policy) & (records["run"] < runs)]
    if rows.empty:
        raise RecordError(f"no records for {spec} under {results_dir} (looked in {results_dir / label / policy})")
    return rows


def compare(results_dir: str | Path, a: str, b: str, runs: int = 3) -> pd.DataFrame:
    """One row per task both sides have, and a pooled row (`task` = "pooled")."""
    results_dir = Path(results_dir)
    labels = {a.partition("/")[0], b.partition("/")[0]}
    records = read_records(results_dir, labels)
    ra, rb = _side(records, a, results_dir, runs), _side(records, b, results_dir, runs)
    rows = []
    for task in sorted(set(ra["task"]) & set(rb["task"])):
        rows.append(_row(task, paired_test(ra[ra["task"] == task], rb[rb["task"] == task])))
    if not rows:
        raise RecordError(f"{a} and {b} share no task under {results_dir}")
    rows.append(_row("pooled", paired_test(ra, rb, keys=("task", "run", "rollout"))))
    return pd.DataFrame(rows, columns=list(COLUMNS))


def _row(task: str, t) -> dict:
    n = max(t.n_pairs, 1)
    return dict(task=task, pairs=t.n_pairs, a_rate=100 * t.a_success / n, b_rate=100 * t.b_success / n,
                a_only=t.a_only, b_only=t.b_only, p_a_greater=t.p_value)
