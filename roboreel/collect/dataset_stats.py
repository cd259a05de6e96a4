"""Statistics of the collected robot data beside the paper's (its data table, robot columns).

    python -m roboreel.collect stats [root=<data.root>] [out=results/data]

Writes ``robot_data.csv`` and ``robot_data.md``: per task and condition the trajectories
on disk and their length in control steps (mean, std), beside the paper's mean and std.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from roboreel.collect.record import data_root, episode_dirs, read_meta

# The paper's data table (appendix), robot trajectories: length in steps, mean and std.
PAPER_STEPS = {"bowl_in_plate": (262, 19), "close_drawer": (185, 22), "empty_basket": (498, 57),
               "open_lid": (268, 5), "pick_cube": (139, 14), "press_toaster": (112, 21),
               "push_cube": (135, 6), "stack_cups": (515, 50), "toys_in_basket": (436, 36),
               "toys_in_drawer": (489, 29)}


def robot_stats(root: str | Path | None = None) -> pd.DataFrame:
    root = Path(root).expanduser() if root else data_root()
    rows = []
    for task, (mean, std) in PAPER_STEPS.items():
        for cond in ("ND", "WD"):
            folder = root / "robot" / task / cond
            steps = [read_meta(e)["steps"] for e in episode_dirs(folder)]
            meta = read_meta(episode_dirs(folder)[0]) if steps else {}
            rows.append(dict(task=task, condition=cond, trajectories=len(steps),
                             steps_mean=round(float(np.mean(steps)), 1) if steps else None,
                             steps_std=round(float(np.std(steps)), 1) if steps else None,
                             paper_steps_mean=mean, paper_steps_std=std,
                             cameras=",".join(meta.get("cameras", [])),
                             size=f"{meta['width']}x{meta['height']}" if meta else ""))
    return pd.DataFrame(rows)


def write_stats(root=None, out: str | Path = "results/data") -> Path:
    frame = robot_stats(root)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    frame.to_csv(out / "robot_data.csv", index=False)
    lines = ["# Collected robot data vs the paper's", "",
             "Length in control steps (30 Hz). Collected with `python -m roboreel.collect`; "
             "rows with 0 trajectories are not collected on this machine yet.", "",
             "| task | cond | trajectories | steps mean | std | paper mean | paper std | cameras | size |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in frame.itertuples():
        lines.append(f"| {r.task} | {r.condition} | {r.trajectories} | {r.steps_mean if r.trajectories else '-'} | "
                     f"{r.steps_std if r.trajectories else '-'} | {r.paper_steps_mean} | {r.paper_steps_std} | "
                     f"{r.cameras or '-'} | {r.size or '-'} |")
    (out / "robot_data.md").write_text("\n".join(lines) + "\n")
    return out / "robot_data.md"
