"""Hydra callbacks: aggregate the suite's table when a multirun ends.

A callback runs in the launching process, so it works with any launcher (basic,
submitit_local, submitit_slurm) once every job has written its records. Jobs of a sweep
that keeps going and failed (`roboreel.protocol.failures`) are listed after the table,
and the multirun then exits non-zero: the table is written, and nobody mistakes it for
a finished one. Failures an earlier sweep left in cells this one did not run (a re-run of
one row beside a row that needs a VLM endpoint) are listed apart and do not fail it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from hydra.utils import to_absolute_path
from omegaconf import DictConfig

from roboreel.protocol.identity import sweep_labels


class SweepFailed(SystemExit):
    """Jobs of the sweep failed; the table was written with their cells footnoted.

    A `SystemExit` (its message on stderr, status 1): Hydra turns any `Exception` a callback
    raises into a warning, and a sweep with failed jobs must not exit 0.
    """


def _failure_files(results_dir: Path, labels) -> list[Path]:
    from roboreel.protocol.failures import failure_files
    from roboreel.results.training_seeds import seed_roots

    return [p for root in seed_roots(results_dir).values() for p in failure_files(root, labels)]


def _listed(failures) -> str:
    return "\n".join(f"  {f.label} {f.policy} {f.task} run {f.run}: {f.reason}" for f in failures)


class AggregateTables(Callback):
    """Writes table.csv / table.tex / the chart of the swept suite, and prints the table."""

    def __init__(self) -> None:
        self._standing: dict = {}  # failure files before the sweep, and their stamps

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        from roboreel.protocol.failures import failure_stamps

        results_dir = Path(to_absolute_path(str(config.results_dir)))
        self._standing = failure_stamps(_failure_files(results_dir, sweep_labels(config)))

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        from roboreel.protocol.failures import failure_stamps, read_failure
        from roboreel.results import aggregate_results, format_table_text
        from roboreel.results.training_seeds import seed_roots, write_seed_tables

        results_dir = Path(to_absolute_path(str(config.results_dir)))
        if not results_dir.exists():
            print(f"[roboreel] no results under {results_dir}: nothing to aggregate")
            return
        labels, rollouts = sweep_labels(config), int(config.eval.rollouts)
        roots = seed_roots(results_dir)  # a sweep over train_seed records each seed apart
        tables = {}
        for seed, root in roots.items():
            found = aggregate_results(root, expected_runs=int(config.eval.runs), labels=labels,
                                      expected_rollouts=rollouts, compile_pdf=True)
            for name, frame in found.items():
                tables[name] = tables.get(name, 0) + 1
                print(f"\n[roboreel] {name} table{'' if seed == 0 else f' (training seed {seed})'} -> "
                      f"{root / name}/table.{{csv,tex}}")
                print(format_table_text(frame))
        for name, n_seeds in tables.items():
            if n_seeds > 1 and write_seed_tables(results_dir, name, rollouts) is not None:
                print(f"\n[roboreel] {name} over {n_seeds} training seeds -> {results_dir}/seeds/{name}/table.{{csv,tex}}")
        stamps = failure_stamps(_failure_files(results_dir, labels))
        earlier = [read_failure(p) for p, st in stamps.items() if self._standing.get(p) == st]
        failed = [read_failure(p) for p, st in stamps.items() if self._standing.get(p) != st]
        if earlier:
            print(f"\n[roboreel] {len(earlier)} cell run{'s' if len(earlier) != 1 else ''} of the table failed in an "
                  "earlier sweep and were not run by this one (footnoted in the table):\n" + _listed(earlier))
        if failed:
            raise SweepFailed(f"{len(failed)} job{'s' if len(failed) != 1 else ''} of the sweep failed (their cells "
                              "are footnoted in the table; the errors and tracebacks are in "
                              f"<results_dir>/<label>/<policy>/<task>/run<K>.failed.json; rerun the sweep "
                              "after fixing them: finished rollouts are kept):\n" + _listed(failed))
