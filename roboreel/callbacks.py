"""Hydra callbacks: aggregate the suite's table when a multirun ends.

A callback runs in the launching process, so it works with any launcher (basic,
submitit_local, submitit_slurm) once every job has written its records.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from hydra.utils import to_absolute_path
from omegaconf import DictConfig

from roboreel.protocol.identity import sweep_labels


class AggregateTables(Callback):
    """Writes table.csv / table.tex / the chart of the swept suite, and prints the table."""

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        from roboreel.results import aggregate_results, format_table_text

        results_dir = Path(to_absolute_path(str(config.results_dir)))
        if not results_dir.exists():
            print(f"[roboreel] no results under {results_dir}: nothing to aggregate")
            return
        tables = aggregate_results(results_dir, expected_runs=int(config.eval.runs), labels=sweep_labels(config),
                                   expected_rollouts=int(config.eval.rollouts))
        for name, frame in tables.items():
            print(f"\n[roboreel] {name} table -> {results_dir / name}/table.{{csv,tex}}")
            print(format_table_text(frame))
