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

from roboreel.results.records import ERROR_REASONS

# The two-sided 95% normal quantile, to the precision scipy gives.
Z_95 = 1.959963984540054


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
        complete: whether ``n_runs`` reaches the expected number of runs.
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


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval for a binomial proportion, in percent.

    Args:
        successes: number of successes.
        n: number of trials.
        z: the normal quantile (95% two-sided by default).

    Returns:
        ``(low, high)`` in percent; ``(nan, nan)`` when ``n`` is 0.
    """
    if n <= 0:
        return math.nan, math.nan
    p = successes / n
    denominator = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z / denominator * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # Clamp only the floating-point dust at the ends (0/n, n/n).
    return max(0.0, centre - half) * 100, min(1.0, centre + half) * 100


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


def cell_stats(records: pd.DataFrame | list[dict], expected_runs: int = 3) -> CellStats:
    """Compute a cell's statistics from its records.

    Args:
        records: the cell's rollout records (columns ``run``, ``success`` and optionally
            ``failure_reason``), as a DataFrame or a list of record dicts.
        expected_runs: the protocol's number of runs; fewer makes the cell incomplete.

    Returns:
        The cell's ``CellStats``.
    """
    frame = pd.DataFrame(records) if not isinstance(records, pd.DataFrame) else records
    if frame.empty:
        return CellStats({}, math.nan, math.nan, math.nan, math.nan, 0, 0, 0, 0, False)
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
        complete=len(run_rates) >= expected_runs,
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
