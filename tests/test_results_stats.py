"""Statistics and record reading of roboreel.results, against hand-computed values."""

import json
import math

import pytest

from roboreel.results import cell_stats, read_records, wilson_interval
from roboreel.results.frame import RecordError, RecordWarning
from roboreel.results.stats import format_mean_sem, round_1


def _records(run, successes, n, **extra):
    return [
        {
            "task": "pick_cube",
            "suite": "ND",
            "policy": "p",
            "run": run,
            "rollout": i,
            "success": i < successes,
            **extra,
        }
        for i in range(n)
    ]


def _write(path, lines):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(line + "\n" for line in lines))


def test_paper_example_100_100_95():
    records = _records(0, 20, 20) + _records(1, 20, 20) + _records(2, 19, 20)
    stats = cell_stats(records)
    assert stats.run_rates == {0: 100.0, 1: 100.0, 2: 95.0}
    assert stats.mean == pytest.approx(98.3333333)
    # std(100, 100, 95; ddof=1) = 2.88675; / sqrt(3) = 1.66667
    assert stats.sem == pytest.approx(1.6666667)
    assert format_mean_sem(stats.mean, stats.sem) == "98.3 ± 1.7"
    assert (stats.n_rollouts, stats.n_success, stats.n_runs, stats.complete) == (60, 59, 3, True)


def test_rates_use_the_records_count_not_twenty():
    # SeeDo-like: runs with 23, 20 and 21 finished rollouts.
    records = _records(0, 17, 23) + _records(1, 14, 20) + _records(2, 15, 21)
    stats = cell_stats(records)
    assert stats.run_rates[0] == pytest.approx(73.9130435)  # 17 / 23
    assert stats.run_rates[1] == pytest.approx(70.0)
    assert stats.run_rates[2] == pytest.approx(71.4285714)  # 15 / 21
    assert stats.mean == pytest.approx(71.7805383)
    assert stats.sem == pytest.approx(1.1432247)  # sqrt(7.8417 / 2) / sqrt(3)
    assert format_mean_sem(stats.mean, stats.sem) == "71.8 ± 1.1"
    assert stats.n_rollouts == 64


def test_wilson_interval_hand_values():
    # 10 / 20: centre 0.5, half-width 1.96/1.19207 * sqrt(0.0125 + 0.0024) = 0.2007.
    low, high = wilson_interval(10, 20)
    assert low == pytest.approx(29.9298, abs=1e-3)
    assert high == pytest.approx(70.0702, abs=1e-3)
    # 0 / 20: upper end z^2 / (n + z^2) = 3.8415 / 23.8415.
    assert wilson_interval(0, 20) == pytest.approx((0.0, 16.1125), abs=1e-3)
    assert wilson_interval(20, 20) == pytest.approx((83.8875, 100.0), abs=1e-3)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_cell_wilson_is_over_all_rollouts():
    stats = cell_stats(_records(0, 5, 10) + _records(1, 5, 10))
    assert (stats.wilson_low, stats.wilson_high) == pytest.approx(wilson_interval(10, 20))


def test_single_run_has_no_sem_and_is_incomplete():
    stats = cell_stats(_records(0, 19, 20), expected_runs=3)
    assert stats.mean == 95.0
    assert math.isnan(stats.sem)
    assert not stats.complete
    assert format_mean_sem(stats.mean, stats.sem) == "95.0 ± —"
    assert cell_stats(_records(0, 19, 20), expected_runs=1).complete


def test_errored_rollouts_are_failures_counted_apart():
    records = _records(0, 0, 2, failure_reason="policy_error")
    records += _records(0, 0, 1, failure_reason="env_error")
    records += _records(0, 0, 1, failure_reason="timeout")
    records += _records(0, 1, 1, failure_reason=None)
    stats = cell_stats(records, expected_runs=1)
    assert stats.n_errors == 3  # a timeout is an ordinary failure
    assert stats.n_rollouts == 5
    assert stats.mean == pytest.approx(20.0)


def test_one_decimal_rounds_half_up():
    assert round_1(71.25) == "71.3"
    assert round_1(0.05) == "0.1"
    assert round_1(98.33333) == "98.3"
    assert round_1(100) == "100.0"


def test_truncated_last_line_is_skipped_with_a_warning(tmp_path):
    good = [json.dumps(r) for r in _records(0, 2, 3)]
    _write(tmp_path / "ND" / "p" / "pick_cube" / "run0.jsonl", [*good, '{"task": "pick_cu'])
    with pytest.warns(RecordWarning, match="truncated last line"):
        frame = read_records(tmp_path)
    assert len(frame) == 3
    assert frame["success"].sum() == 2


def test_duplicate_run_rollout_is_refused(tmp_path):
    lines = [json.dumps(r) for r in _records(0, 0, 3)]  # rollouts 0, 1, 2 all failed
    again = {"task": "pick_cube", "suite": "ND", "policy": "p", "run": 0, "rollout": 1, "success": True}
    _write(tmp_path / "ND" / "p" / "pick_cube" / "run0.jsonl", [*lines, json.dumps(again)])
    with pytest.raises(RecordError, match=r"run0.jsonl: rollout 1 of run 0 is recorded 2 times \(lines 2, 4\)"):
        read_records(tmp_path)


def test_non_boolean_success_is_refused(tmp_path):
    bad = {"task": "pick_cube", "suite": "ND", "policy": "p", "run": 0, "rollout": 0, "success": 1}
    _write(tmp_path / "ND" / "p" / "pick_cube" / "run0.jsonl", [json.dumps(bad)])
    with pytest.raises(RecordError, match=r"run0.jsonl:1: 'success' is 1, not true or false"):
        read_records(tmp_path)


def test_minimal_records_from_other_writers(tmp_path):
    minimal = [
        {"task": "pick_cube", "suite": "WD", "policy": "p", "run": 1, "success": s}
        for s in (True, False, True, True)
    ]
    _write(tmp_path / "WD" / "p" / "pick_cube" / "run1.jsonl", [json.dumps(r) for r in minimal])
    frame = read_records(tmp_path)
    # Without a rollout index no line can be a repeat: all four count.
    assert len(frame) == 4
    assert set(frame["label"]) == {"WD"}
    assert cell_stats(frame, expected_runs=2, expected_rollouts=4).mean == 75.0
    assert frame["failure_reason"].isna().all()


def test_record_without_success_is_an_error(tmp_path):
    _write(
        tmp_path / "ND" / "p" / "pick_cube" / "run0.jsonl",
        [json.dumps({"task": "pick_cube", "suite": "ND", "policy": "p", "run": 0})],
    )
    with pytest.raises(ValueError, match="success"):
        read_records(tmp_path)


def test_bad_middle_line_is_skipped_and_folders_decide_the_cell(tmp_path):
    lines = [json.dumps(r) for r in _records(0, 1, 2)]
    misplaced = {
        "task": "push_cube",
        "suite": "ND",
        "policy": "p",
        "run": 0,
        "rollout": 5,
        "success": True,
    }
    path = tmp_path / "ND" / "p" / "pick_cube" / "run0.jsonl"
    _write(path, [lines[0], "not json", lines[1], json.dumps(misplaced)])
    with pytest.warns(RecordWarning) as caught:
        frame = read_records(tmp_path)
    messages = " ".join(str(w.message) for w in caught)
    assert "line that is not JSON" in messages and "counted where they lie" in messages
    assert len(frame) == 3
    assert set(frame["task"]) == {"pick_cube"}
