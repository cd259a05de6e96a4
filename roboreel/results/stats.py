"""Statistics of one cell (task x suite x policy): run rates, mean +- SEM, Wilson interval.

A run's success rate is its successes over the records it has (never an assumed 20),
times 100. A cell reports the mean of its run rates and the standard error of that mean
(sample standard deviation, ddof=1, over sqrt(number of runs)); with one run the SEM is
undefined (NaN). Errored rollouts (``policy_error``, ``env_error``) are failures, counted
apart as well.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from decimal import ROUND_HALF_UP, Decimal

import pandas as pd
from scipy.stats import binomtest

from roboreel.protocol.records import ERROR_REASONS

PAPER_ROLLOUTS = 20

@dataclass(frozen=True)
class CellStats:
    """The numbers of one cell.

    Attributes:
        run_rates: success rate (percent) of each run, by run index.
        mean: mean of the run rates (percent); NaN with no records.
        sem: standard error of the mean (percent); NaN with fewer than two runs.
        wilson_low: lower end of the 95% Wilson interval over all rollouts (percent).
        wilson_high: upper end of that interval (percent).
        n_rollouts: rollouts recorded.
        n_success: successful rollouts.
        n_errors: rollouts that ended in ``policy_error`` or ``env_error``.
        n_runs: runs with at least one record.
        complete: exactly the expected runs, each with its expected rollouts.
        incomplete: why not ('' when complete).
    """

    run_rates: dict[int, float]
    mean: float
    sem: float
    wilson_low: float
    wilson_high: float
    n_rollouts: int
    n_success: int
    n_errors: int
    n_runs: int
    complete: bool
    incomplete: str = ""


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval for a binomial proportion, in percent (scipy's `proportion_ci`).

    Args:
        successes: number of successes.
        n: number of trials.
        confidence: the interval's confidence level.

    Returns:
        ``(low, high)`` in percent; ``(nan, nan)`` when ``n`` is 0.
    """
    if n <= 0:
        return math.nan, math.nan
    ci = binomtest(int(successes), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low) * 100, float(ci.high) * 100


@dataclass(frozen=True)
class PairedTest:
    """A one-sided exact (McNemar) test that A succeeds more often than B on the same starts.

    Attributes:
        n_pairs: rollouts matched by (run, rollout), so by bank entry.
        a_only: pairs where only A succeeded; b_only: where only B did.
        p_value: P(at least `a_only` of the discordant pairs favour A | no difference).
    """

    n_pairs: int
    a_success: int
    b_success: int
    a_only: int
    b_only: int
    p_value: float


def paired_test(a: pd.DataFrame, b: pd.DataFrame, keys: tuple[str, ...] = ("run", "rollout")) -> PairedTest:
    """McNemar's exact test, one-sided (A > B), on rollouts paired by ``(run, rollout)``.

    Only the discordant pairs carry information: under no difference each favours A with
    probability 1/2, so the p-value is scipy's ``binomtest(a_only, a_only + b_only, 0.5,
    alternative="greater")``; with no discordant pair it is 1.
    """
    keys = list(keys)
    both = a[[*keys, "success"]].merge(b[[*keys, "success"]], on=keys, suffixes=("_a", "_b"))
    sa, sb = both["success_a"].astype(bool), both["success_b"].astype(bool)
    a_only, b_only = int((sa & ~sb).sum()), int((~sa & sb).sum())
    n = a_only + b_only
    p = 1.0 if n == 0 else float(binomtest(a_only, n, 0.5, alternative="greater").pvalue)
    return PairedTest(len(both), int(sa.sum()), int(sb.sum()), a_only, b_only, p)


def mean_sem(rates: list[float]) -> tuple[float, float]:
    """Mean and standard error of the mean (ddof=1) of run rates.

    Args:
        rates: one success rate per run.

    Returns:
        ``(mean, sem)``; the mean is NaN with no runs, the SEM with fewer than two.
    """
    if not rates:
        return math.nan, math.nan
    series = pd.Series(rates, dtype="float64")
    if len(rates) < 2:
        return float(series.mean()), math.nan
    return float(series.mean()), float(series.std(ddof=1) / math.sqrt(len(rates)))


def completeness(runs: dict[int, int], expected_runs: int, expected_rollouts: int) -> str:
    """Why a cell is incomplete ('' when it is complete): runs -> rollouts recorded.

    Complete means exactly runs 0 .. expected_runs-1, each with its `expected_rollouts`.
    """
    why = [f"run {r} missing" for r in range(expected_runs) if r not in runs]
    why += [f"run {r} has {n} of {expected_rollouts} rollouts" for r, n in sorted(runs.items())
            if r < expected_runs and n != expected_rollouts]
    extra = sorted(r for r in runs if r >= expected_runs)
    if extra:
        why.append(f"extra run{'s' if len(extra) > 1 else ''} {', '.join(map(str, extra))} not averaged")
    return "; ".join(why)


def cell_stats(records: pd.DataFrame | list[dict], expected_runs: int = 3,
               expected_rollouts: int = PAPER_ROLLOUTS) -> CellStats:
    """Compute a cell's statistics from its records.

    Only runs 0 .. expected_runs-1 are averaged (an extra run is reported, never folded in).

    Args:
        records: the cell's rollout records (columns ``run``, ``success`` and optionally
            ``failure_reason``), as a DataFrame or a list of record dicts.
        expected_runs: the protocol's number of runs.
        expected_rollouts: the rollouts each run must hold.

    Returns:
        The cell's ``CellStats``.
    """
    frame = pd.DataFrame(records) if not isinstance(records, pd.DataFrame) else records
    if frame.empty:
        return CellStats({}, math.nan, math.nan, math.nan, math.nan, 0, 0, 0, 0, False, "no records")
    counts = {int(r): int(n) for r, n in frame["run"].astype(int).value_counts().items()}
    why = completeness(counts, expected_runs, expected_rollouts)
    frame = frame[frame["run"].astype(int) < expected_runs]
    success = frame["success"].astype(bool)
    by_run = success.groupby(frame["run"].astype(int)).mean() * 100
    run_rates = {int(run): float(rate) for run, rate in by_run.items()}
    mean, sem = mean_sem(list(run_rates.values()))
    n_success, n_rollouts = int(success.sum()), len(frame)
    low, high = wilson_interval(n_success, n_rollouts)
    reasons = frame["failure_reason"] if "failure_reason" in frame else pd.Series(dtype=object)
    return CellStats(
        run_rates=run_rates,
        mean=mean,
        sem=sem,
        wilson_low=low,
        wilson_high=high,
        n_rollouts=n_rollouts,
        n_success=n_success,
        n_errors=int(reasons.isin(ERROR_REASONS).sum()),
        n_runs=len(run_rates),
        complete=not why,
        incomplete=why,
    )


def round_1(value: float) -> str:
    """Format a percentage with one decimal, rounding halves up (71.25 -> "71.3").

    Python's own formatting rounds halves to even; the paper's tables read as rounded
    half up, and the decimal text of the float is what is rounded.
    """
    return str(Decimal(repr(float(value))).quantize(Decimal("0.1"), rounding=ROUND_HALF_UP))


def format_mean_sem(mean: float, sem: float, plus_minus: str = "±") -> str:
    """A cell as text: ``"98.3 ± 1.7"``; ``"95.0 ± —"`` when the SEM is undefined.

    Args:
        mean: the mean (percent).
        sem: the SEM (percent), NaN when undefined.
        plus_minus: the separator sign (``\\pm`` for LaTeX).

    Returns:
        The formatted cell.
    """
    if math.isnan(sem):
        return f"{round_1(mean)} {plus_minus} —"
    return f"{round_1(mean)} {plus_minus} {round_1(sem)}"
