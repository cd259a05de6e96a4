"""Every committed table is re-made from its committed records, byte for byte."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import pandas as pd
import pytest

from roboreel.results import aggregate_results
from roboreel.results.manifest import MANIFEST, check_manifest
from roboreel.results.tables import find_labels, group_labels

RESULTS = Path(__file__).resolve().parents[1] / "results"
TABLES = RESULTS / "tables"


def committed_tables() -> list[tuple[Path, str]]:
    """(results root, table) for every committed table that sits beside its records."""
    roots = sorted({p.parent.parent for p in RESULTS.rglob("table.csv")})
    return [(root, table) for root in roots if find_labels(root)
            for table in group_labels(find_labels(root)) if (root / table / "table.csv").is_file()]


def test_the_committed_records_match_their_manifest():
    assert (TABLES / MANIFEST).is_file(), f"{TABLES}: committed tables need their {MANIFEST}"
    assert check_manifest(TABLES) == []


@pytest.mark.parametrize("root, table", committed_tables(),
                         ids=lambda v: str(v.relative_to(RESULTS)) if isinstance(v, Path) else v)
def test_a_committed_table_is_its_records_reaggregated(tmp_path, root, table):
    for label in find_labels(root):  # every label: a table reads its shuffled twin's; only records are copied
        shutil.copytree(root / label, tmp_path / label, ignore=shutil.ignore_patterns("table*", "chart.*"))
    committed = pd.read_csv(root / table / "table.csv")  # the protocol it was made under
    runs, rollouts = int(committed["expected_runs"].iloc[0]), int(committed["expected_rollouts"].iloc[0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a skipped line would be a number the records do not back
        aggregate_results(tmp_path, expected_runs=runs, labels=[table], expected_rollouts=rollouts, charts=False)
    for name in ("table.csv", "table.tex"):
        assert (tmp_path / table / name).read_bytes() == (root / table / name).read_bytes(), (root, table, name)
