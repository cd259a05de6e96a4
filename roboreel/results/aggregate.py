"""Re-aggregate a results folder: ``table.csv``, ``table.tex`` and a chart per table."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import pandas as pd

from roboreel.results.document import compile_table, render_float
from roboreel.results.frame import read_records
from roboreel.results.latex import render_latex
from roboreel.results.metadata import default_conf_dirs
from roboreel.results.plots import write_chart
from roboreel.results.tables import build_table_frame, find_labels, group_labels


def aggregate_results(
    results_dir: str | Path,
    expected_runs: int = 3,
    labels: Iterable[str] | None = None,
    expected_rollouts: int = 20,
    *,
    conf_dirs: Sequence[str | Path] | None = None,
    charts: bool = True,
    compile_pdf: bool = False,
) -> dict[str, pd.DataFrame]:
    """Aggregate every suite label under a results folder and write its table files.

    Each table goes to ``<results_dir>/<table>/``: ``table.csv``, ``table.tex`` (the bare
    tabular, to ``\\input``), ``table_float.tex`` (the captioned ``table*``), with
    ``compile_pdf`` its ``table.pdf`` / ``table.png`` where TeX is installed, and with
    ``charts``, ``chart.png`` / ``chart.pdf``. A table is named by its suite: labels
    ``PD-clean`` and ``PD-distract`` make the one table ``PD`` (both settings); any other
    label is a table of its own.

    Args:
        results_dir: the results folder (``<label>/<policy>/<task>/run<K>.jsonl``).
        expected_runs: the protocol's runs per cell; a cell with other runs is incomplete.
        labels: labels or table names to aggregate (a table's other settings come
            along); ``None`` for every label found.
        expected_rollouts: the rollouts every run must hold (fewer: a smoke table).
        conf_dirs: config folders for policy / task YAML (default: the repo's ``conf``).
        charts: whether to draw the charts.
        compile_pdf: whether to compile each float (``pdflatex``, then ``pdftoppm``).

    Returns:
        Table name (``ND``, ``PD``, ...) -> its frame, as written to ``table.csv``.
    """
    results_dir = Path(results_dir)
    conf_dirs = tuple(Path(d) for d in conf_dirs) if conf_dirs else default_conf_dirs()
    groups = group_labels(find_labels(results_dir), labels)
    # every label: a policy's cells in one table may be its records of another (PolicyMeta.reuses)
    records = read_records(results_dir, find_labels(results_dir))
    frames = {}
    for table, table_labels in groups.items():
        frame = build_table_frame(results_dir, records, table_labels, expected_runs, conf_dirs, expected_rollouts)
        if frame.empty:
            continue
        out_dir = results_dir / table
        out_dir.mkdir(parents=True, exist_ok=True)
        frame.to_csv(out_dir / "table.csv", index=False)
        tabular = render_latex(frame, expected_rollouts)
        (out_dir / "table.tex").write_text(tabular, encoding="utf-8")
        (out_dir / "table_float.tex").write_text(render_float(frame, table, tabular, expected_rollouts),
                                                 encoding="utf-8")
        if compile_pdf:
            compile_table(out_dir)
        if charts:
            write_chart(frame, out_dir, title=table)
        frames[table] = frame
    return frames
