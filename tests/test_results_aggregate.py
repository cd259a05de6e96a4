"""aggregate_results, table.csv, charts, the text table and the CLI of roboreel.results."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from roboreel.results import aggregate_results, format_table_text
from roboreel.results.plots import build_chart

REPO_ROOT = Path(__file__).resolve().parents[1]


def _write_run(root, label, policy, task, run, successes, n=20):
    path = root / label / policy / task / f"run{run}.jsonl"
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [
        json.dumps(
            {
                "task": task,
                "suite": label,
                "policy": policy,
                "run": run,
                "rollout": i,
                "success": i < successes,
            }
        )
        for i in range(n)
    ]
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture
def results(tmp_path):
    """ND with one policy (runs 100, 100, 95 and a 2-run cell) and PD in both settings."""
    root = tmp_path / "results"
    for run, successes in enumerate([20, 20, 19]):
        _write_run(root, "ND", "oracle", "pick_cube", run, successes)
    for run, (successes, n) in enumerate([(17, 23), (14, 20)]):
        _write_run(root, "ND", "oracle", "push_cube", run, successes, n)
    for run in range(3):
        _write_run(root, "PD-clean", "point_policy", "push_cube", run, 16)
        _write_run(root, "PD-distract", "point_policy", "push_cube", run, 8 + run)
    for label in ("PD-clean", "PD-distract"):  # the runner writes one per policy folder
        meta = {"name": "point_policy", "display_name": "PointPolicy", "family": "pose_defined"}
        (root / label / "point_policy" / "policy.json").write_text(json.dumps(meta))
    return root


def test_aggregate_writes_every_table(results):
    frames = aggregate_results(results)
    assert sorted(frames) == ["ND", "PD"]
    for table in ("ND", "PD"):
        for name in ("table.csv", "table.tex", "chart.png", "chart.pdf"):
            assert (results / table / name).stat().st_size > 0, (table, name)
    assert not (results / "PD-clean" / "table.csv").exists()


def test_table_csv_values(results):
    aggregate_results(results, charts=False)
    frame = pd.read_csv(results / "ND" / "table.csv").set_index("task")
    for column in (
        "label",
        "policy",
        "display_name",
        "family",
        "run0",
        "run1",
        "run2",
        "mean",
        "sem",
        "wilson_low",
        "wilson_high",
        "n_rollouts",
        "n_success",
        "n_errors",
        "n_runs",
        "complete",
    ):
        assert column in frame.columns
    pick = frame.loc["pick_cube"]
    assert (pick["run0"], pick["run1"], pick["run2"]) == (100.0, 100.0, 95.0)
    assert pick["mean"] == pytest.approx(98.333333) and pick["sem"] == pytest.approx(1.666667)
    assert (pick["n_rollouts"], pick["n_success"], pick["n_runs"]) == (60, 59, 3)
    assert pick["family"] == "reference" and bool(pick["complete"])
    push = frame.loc["push_cube"]
    assert push["run0"] == pytest.approx(73.913043) and push["run1"] == 70.0
    assert math.isnan(push["run2"]) and not bool(push["complete"])
    assert push["n_rollouts"] == 43


def test_pd_table_holds_both_settings(results):
    frames = aggregate_results(results, labels=["PD-clean"], charts=False)
    assert list(frames) == ["PD"]  # one PD label brings its other setting along
    frame = frames["PD"].set_index("setting")
    assert frame.loc["clean", "mean"] == 80.0
    assert frame.loc["distract", "mean"] == pytest.approx(45.0)  # 40, 45, 50
    tex = (results / "PD" / "table.tex").read_text()
    assert tex.index("Without distractors") < tex.index("With distractors")
    text = format_table_text(frames["PD"])
    assert "80.0 ± 0.0" in text and "45.0 ± 2.9" in text and "[distract]" in text


def test_text_table_marks_incomplete_cells(results):
    text = format_table_text(aggregate_results(results, charts=False)["ND"])
    assert "Pick Cube" in text and "98.3 ± 1.7" in text
    assert "72.0 ± 2.0 †" in text  # (73.9 + 70.0) / 2, SEM 3.913 / sqrt(2)
    assert "† incomplete: Oracle push_cube: run 2 missing; run 0 has 23 of 20 rollouts" in text


def test_completeness_needs_exactly_the_expected_runs_and_rollouts(results):
    frame = aggregate_results(results, expected_runs=2, labels=["ND"], charts=False)["ND"].set_index("task")
    # Three runs where two are expected: the extra one is flagged and never averaged in.
    assert not frame.at["pick_cube", "complete"]
    assert frame.at["pick_cube", "incomplete"] == "extra run 2 not averaged"
    assert frame.at["pick_cube", "mean"] == 100.0 and frame.at["pick_cube", "n_rollouts"] == 40
    assert frame.at["push_cube", "incomplete"] == "run 0 has 23 of 20 rollouts"
    smoke = aggregate_results(results, expected_runs=3, expected_rollouts=20, labels=["PD"], charts=False)["PD"]
    assert smoke["complete"].all()


def test_cli_prints_the_tables(results):
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT), "PYTHONIOENCODING": "utf-8"}
    done = subprocess.run(
        [sys.executable, "-m", "roboreel.results", str(results), "--runs", "3", "--no-charts"],
        capture_output=True,
        text=True,
        env=env,
        cwd=REPO_ROOT,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert "== ND" in done.stdout and "== PD" in done.stdout
    assert "98.3 ± 1.7" in done.stdout
    assert (results / "ND" / "table.tex").is_file()


def test_cli_without_records_fails_clearly(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    done = subprocess.run(
        [sys.executable, "-m", "roboreel.results", str(tmp_path)],
        capture_output=True,
        text=True,
        env=env,
        cwd=REPO_ROOT,
        timeout=60,
    )
    assert done.returncode == 1
    assert "no records found" in done.stderr


def test_pd_chart_shows_clean_and_distract_bars(results):
    frame = aggregate_results(results, labels=["PD"], charts=False)["PD"]
    axes = build_chart(frame, "PD").axes[0]
    legend = [t.get_text() for t in axes.get_legend().get_texts()]
    assert legend == ["PointPolicy (Without distractors)", "PointPolicy (With distractors)"]
    heights = [
        [bar.get_height() for bar in bars] for bars in axes.containers if hasattr(bars, "patches")
    ]
    assert heights == [[80.0], [pytest.approx(45.0)]]


def test_a_policy_that_trains_on_nothing_shows_its_wd_records_in_the_ed_table(tmp_path):
    """SeeDo's ED cells are its WD records (reuses: {ED: WD}), footnoted; others keep their own."""
    root = tmp_path / "results"
    for run in range(3):
        _write_run(root, "WD", "seedo", "bowl_in_plate", run, 15 + run)
        _write_run(root, "ED", "oracle", "bowl_in_plate", run, 20)
    meta = {"name": "seedo", "display_name": "SeeDo", "family": "explicit", "tasks": ["bowl_in_plate"],
            "reuses": {"ED": "WD"}}
    (root / "WD" / "seedo" / "policy.json").write_text(json.dumps(meta))
    frames = aggregate_results(root, charts=False)
    ed, wd = (frames[k].set_index("policy") for k in ("ED", "WD"))
    assert ed.loc["seedo", "mean"] == wd.loc["seedo", "mean"] == pytest.approx(80.0)
    assert ed.loc["seedo", "reused_from"] == "WD" and pd.isna(ed.loc["oracle", "reused_from"])
    assert "SeeDo: trains on nothing, so its ED cells are its WD records" in (root / "ED/table.tex").read_text()
    assert "trains on nothing" not in (root / "WD/table.tex").read_text()
