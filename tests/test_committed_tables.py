"""Every committed table is re-made from its committed records, byte for byte."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import pytest

from roboreel.results import aggregate_results
from roboreel.results.manifest import MANIFEST, check_manifest
from roboreel.results.tables import find_labels, group_labels

TABLES = Path(__file__).resolve().parents[1] / "results" / "tables"


def test_the_committed_records_match_their_manifest():
    assert (TABLES / MANIFEST).is_file(), f"{TABLES}: committed tables need their {MANIFEST}"
    assert check_manifest(TABLES) == []


@pytest.mark.parametrize("table", sorted(group_labels(find_labels(TABLES))) if TABLES.is_dir() else [])
def test_a_committed_table_is_its_records_reaggregated(tmp_path, table):
    labels = group_labels(find_labels(TABLES))[table]
    for label in labels:  # only the records and policy metadata: the tables are re-made
        shutil.copytree(TABLES / label, tmp_path / label, ignore=shutil.ignore_patterns("table.*", "chart.*"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a skipped line would be a number the records do not back
        aggregate_results(tmp_path, labels=[table], charts=False)
    for name in ("table.csv", "table.tex"):
        assert (tmp_path / table / name).read_bytes() == (TABLES / table / name).read_bytes(), (table, name)
