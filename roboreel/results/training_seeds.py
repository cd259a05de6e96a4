"""The spread over training seeds, beside the evaluation SEM.

The paper trains one seed per learned row; `python train.py -m ... train.seed=42,43,44`
trains more, and `python run.py -m +sweep=ND train_seed=42,43,44` evaluates each
(records under `<results_dir>/seed<S>/`; seed 0, the default, under `<results_dir>/`).
Each seed's table stands alone; this module puts them side by side in
`<results_dir>/seeds/<table>/table.{csv,tex}`: a cell is the mean over seeds of the cell
means, ``± s`` the evaluation SEM (over runs, averaged over the seeds) and ``(± t)`` the
sample standard deviation of the cell mean over the seeds.
"""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd

from roboreel.results.latex import render_latex
from roboreel.results.tables import STATUS_EVALUATED

SEED_FOLDER = re.compile(r"seed(\d+)$")
KEYS = ["label", "policy", "task"]


def seed_roots(results_dir: str | Path) -> dict[int, Path]:
    """Training seed -> the results folder of its evaluation (0: `results_dir` itself)."""
    results_dir = Path(results_dir)
    roots = {0: results_dir}
    for folder in sorted(results_dir.glob("seed*")):
        match = SEED_FOLDER.match(folder.name)
        if match and folder.is_dir():
            roots[int(match[1])] = folder
    return roots


def seed_frame(frames: dict[int, pd.DataFrame]) -> pd.DataFrame:
    """One table from its per-seed frames: the mean over seeds, `eval_sem`, `seed_sd`, `n_seeds`.

    A cell is evaluated when at least one seed evaluated it; its seeds are listed in `seeds`.
    """
    stacked = pd.concat([f.assign(train_seed=s) for s, f in frames.items()], ignore_index=True)
    evaluated = stacked[stacked["status"] == STATUS_EVALUATED]
    spread = evaluated.groupby(KEYS, sort=False).agg(
        mean=("mean", "mean"), eval_sem=("sem", "mean"), seed_sd=("mean", lambda m: m.std(ddof=1)),
        n_seeds=("mean", "size"), seeds=("train_seed", lambda s: ",".join(map(str, sorted(s)))),
        n_errors=("n_errors", "sum"), complete=("complete", "all"))
    first = stacked.drop_duplicates(KEYS).set_index(KEYS)
    out = first.drop(columns=[c for c in spread.columns if c in first.columns])
    out = out.join(spread, how="left").reset_index()
    out["sem"] = out.pop("eval_sem")
    out["status"] = out["status"].where(out["n_seeds"].isna(), STATUS_EVALUATED)
    out["complete"] = out["complete"].fillna(True).astype(bool)
    out["n_errors"] = out["n_errors"].fillna(0)
    out["above_chance"], out["p_vs_random"] = None, float("nan")  # per-seed tests; not pooled here
    out["above_shuffled"], out["p_vs_shuffled"] = None, float("nan")
    return out.drop(columns="train_seed")


def write_seed_tables(results_dir: str | Path, table: str, expected_rollouts: int = 20) -> pd.DataFrame | None:
    """`<results_dir>/seeds/<table>/table.{csv,tex}` when two or more seeds have `<table>/table.csv`."""
    frames = {seed: pd.read_csv(root / table / "table.csv") for seed, root in seed_roots(results_dir).items()
              if (root / table / "table.csv").exists()}
    if len(frames) < 2:
        return None
    frame = seed_frame(frames)
    out_dir = Path(results_dir) / "seeds" / table
    out_dir.mkdir(parents=True, exist_ok=True)
    frame.to_csv(out_dir / "table.csv", index=False)
    (out_dir / "table.tex").write_text(render_latex(frame, expected_rollouts), encoding="utf-8")
    return frame


__all__ = ["seed_frame", "seed_roots", "write_seed_tables"]
