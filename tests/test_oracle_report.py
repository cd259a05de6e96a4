"""The oracle report's figures from a bank's attempts log and suite records."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pandas as pd
import pytest

from roboreel.banks import EvaluationBank
from roboreel.protocol.records import RolloutRecord

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "oracle_report.py"


@pytest.fixture(scope="module")
def report():
    spec = importlib.util.spec_from_file_location("oracle_report", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_build_admission_rate_comes_from_the_attempt_log(report, tmp_path, monkeypatch):
    import roboreel.banks.bank as bank_mod

    rows = [(1_000_000, "admitted", 100, 2.0), (1_000_001, "no_layout", 0, 0.0), (1_000_002, "unsolved", 400, 6.0),
            (1_000_003, "admitted", 120, 3.0), (1_000_003, "admitted", 120, 3.0)]  # a killed build redid a seed
    pd.DataFrame(rows, columns=["seed", "outcome", "steps", "solve_s"]).assign(reason="").to_csv(
        tmp_path / "pick_cube-clean.attempts.csv", index=False)
    monkeypatch.setattr(bank_mod, "DATA_DIR", tmp_path)
    got = report.build_admission("pick_cube", False)
    assert got == dict(build_admitted_pct=pytest.approx(200 / 3), build_attempts=3)
    assert report.build_admission("push_cube", False)["build_attempts"] == 0  # no log


def test_bank_replay_counts_only_records_on_the_current_bank(report, tmp_path):
    sha = EvaluationBank("pick_cube", False).sha256
    folder = tmp_path / "ND" / "oracle" / "pick_cube"
    folder.mkdir(parents=True)
    bank = EvaluationBank("pick_cube", False)
    recs = [dict(success=i != 1, error=None, bank_entry=i, versions=dict(bank_sha256="a smaller bank",
                                                                         bank_entry_sha256=bank.entry_sha256(i)))
            for i in range(3)]
    recs.append(dict(success=True, error=None, bank_entry=3, versions=dict(bank_sha256=sha)))  # before entry digests
    recs.append(dict(success=False, error=None, versions=dict(bank_sha256="an older bank")))
    recs.append(dict(success=False, error=None, bank_entry=4, versions=dict(bank_entry_sha256="another state")))
    cell = dict(task="pick_cube", suite="ND", policy="oracle", run=0)
    lines = [RolloutRecord(**cell, rollout=k, **{"bank_entry": -1, **r}).to_json() + "\n" for k, r in enumerate(recs)]
    (folder / "run0.jsonl").write_text("".join(lines))
    got = report.bank_from_records("pick_cube", False, 4, tmp_path)
    assert got["bank_n"] == 4 and got["bank_success"] == 75.0
    assert report.bank_from_records("pick_cube", False, 5, tmp_path) is None


def test_strict_bank_replay_reads_the_strict_records_only(report, tmp_path):
    bank = EvaluationBank("pick_cube", False)
    cell = dict(task="pick_cube", policy="oracle", run=0)
    for label, success in (("ND", True), ("ND-strict", False)):
        folder = tmp_path / label / "oracle" / "pick_cube"
        folder.mkdir(parents=True)
        lines = [RolloutRecord(**cell, suite=label, rollout=i, bank_entry=i, success=success, error=None,
                               versions=dict(bank_entry_sha256=bank.entry_sha256(i))).to_json() + "\n" for i in range(2)]
        (folder / "run0.jsonl").write_text("".join(lines))
    assert report.bank_from_records("pick_cube", False, 2, tmp_path)["bank_success"] == 100.0
    strict = report.bank_from_records("pick_cube", False, 2, tmp_path, criterion="strict")
    assert strict["bank_success"] == 0.0 and strict["bank_source"] == "ND-strict policy=oracle records"
