"""Bar charts beside each table: mean success rate +- SEM per task and policy.

A table with several settings (PD: clean and distract) shows one bar per policy and
setting, the paper's PointPolicy figure. Figures are built with ``matplotlib.figure``
directly, not ``pyplot``, so no global backend or figure state is touched.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from roboreel.results.latex import SETTING_TITLES
from roboreel.results.metadata import plain_text
from roboreel.results.tables import STATUS_EVALUATED, STATUS_NA, split_label

_HATCHES = ("", "//", "..", "xx")


def _series(frame: pd.DataFrame) -> list[tuple[str, str, pd.DataFrame]]:
    """(legend text, hatch, rows) per bar series, in the table's row order."""
    labels = list(dict.fromkeys(frame["label"]))
    series = []
    for (label, _policy), rows in frame.groupby(["label", "policy"], sort=False):
        name = plain_text(str(rows["display_name"].iloc[0]))
        if len(labels) > 1:
            setting = split_label(label)[1]
            name = f"{name} ({SETTING_TITLES.get(setting, label)})"
        series.append((name, _HATCHES[labels.index(label) % len(_HATCHES)], rows))
    return series


def _label_not_applicable(axes, rows: pd.DataFrame, tasks: list[str], offset: float) -> None:
    # Without a label an N/A cell would read as a 0% bar.
    for task in rows.loc[rows["status"] == STATUS_NA, "task"]:
        axes.text(
            tasks.index(task) + offset,
            1,
            "N/A",
            rotation=90,
            ha="center",
            va="bottom",
            fontsize=6,
            color="0.4",
        )


def build_chart(frame: pd.DataFrame, title: str = "") -> Figure:
    """Draw one table's grouped bar chart.

    Args:
        frame: a table frame (``build_table_frame``).
        title: the chart title, e.g. the suite name.

    Returns:
        The figure; cells without records (N/A, missing) have no bar.
    """
    tasks = sorted(frame["task"].unique())
    headers = frame.drop_duplicates("task").set_index("task")["task_display"]
    series = _series(frame)
    width = 0.8 / max(1, len(series))
    figure = Figure(figsize=(max(6.0, 1.1 * len(tasks) + 0.3 * len(series)), 3.8))
    axes = figure.add_subplot()
    for number, (name, hatch, rows) in enumerate(series):
        cells = rows[rows["status"] == STATUS_EVALUATED].set_index("task")
        x = np.array([tasks.index(t) for t in cells.index], dtype=float)
        offset = (number - (len(series) - 1) / 2) * width
        errors = cells["sem"].astype(float).fillna(0.0).to_numpy()
        axes.bar(
            x + offset,
            cells["mean"].astype(float).to_numpy(),
            width,
            yerr=errors,
            capsize=2,
            label=name,
            hatch=hatch,
            color=f"C{number % 10}",
            edgecolor="black",
            linewidth=0.4,
        )
        _label_not_applicable(axes, rows, tasks, offset)
    axes.set_xticks(range(len(tasks)), [str(headers[t]).replace("\\\\", "\n") for t in tasks])
    axes.set_ylim(0, 105)
    axes.set_ylabel("Success rate (%)")
    axes.set_title(title)
    axes.grid(axis="y", alpha=0.3)
    axes.set_axisbelow(True)
    if series:
        # Outside the axes: bars reach 100% and would hide under the legend.
        axes.legend(fontsize="small", loc="center left", bbox_to_anchor=(1.01, 0.5))
    return figure


def write_chart(frame: pd.DataFrame, out_dir: Path, title: str = "") -> list[Path]:
    """Write ``chart.png`` and ``chart.pdf`` for one table.

    Args:
        frame: a table frame.
        out_dir: the folder of the table's ``table.csv``.
        title: the chart title.

    Returns:
        The two paths written.
    """
    figure = build_chart(frame, title)
    paths = [Path(out_dir) / "chart.png", Path(out_dir) / "chart.pdf"]
    figure.savefig(paths[0], dpi=150, bbox_inches="tight")
    figure.savefig(paths[1], bbox_inches="tight")
    return paths
