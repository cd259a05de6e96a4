"""Paired robot data end to end: collect, export to LeRobot, reload offline, load a batch.

For each task and condition (ND clean, WD distracted): record `--n` oracle trajectories
with `python -m roboreel.collect`'s code, export them to a local LeRobot dataset, reload
it as `LeRobotDataset` with the hub switched off, and draw one DataLoader batch, checking
the five cameras, the 36-d state and the 8-d actions. Prints one line per pair and writes
`results/paired_data/report.md`. The full 100-per-condition collection is the same
command with `n=100` (SPEC section 8); see the README.

    python scripts/paired_data_check.py [--n 5] [--size 64] [--tasks ...] [--root /tmp/roboreel-paired]
"""

from __future__ import annotations

import argparse
import os
import shutil
import time
from pathlib import Path

os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")
os.environ["HF_HUB_OFFLINE"] = "1"  # reloading must not need the hub
REPO = Path(__file__).resolve().parents[1]


def check_pair(task: str, distract: bool, n: int, size: int, root: Path) -> dict:
    import torch

    from roboreel.collect.lerobot_compat import import_lerobot_dataset, video_backend
    from roboreel.collect.lerobot_export import export_lerobot
    from roboreel.collect.record import CAMERAS, collect, episode_dirs, read_meta

    cond = "WD" if distract else "ND"
    collected, exported = root / "collected" / f"{task}-{cond}", root / "lerobot" / f"{task}-{cond}"
    t0 = time.perf_counter()
    collect(task, distract=distract, n=n, width=size, height=size, out=collected, log=None)
    t1 = time.perf_counter()
    shutil.rmtree(exported, ignore_errors=True)
    export_lerobot(collected, exported, log=None)
    t2 = time.perf_counter()
    data = import_lerobot_dataset()(f"roboreel/{task}-{cond}", root=exported, video_backend=video_backend())
    batch = next(iter(torch.utils.data.DataLoader(data, batch_size=4, shuffle=True)))
    shapes = {cam: tuple(batch[f"observation.images.{cam}"].shape) for cam in CAMERAS}
    ok = (all(s == (4, 3, size, size) for s in shapes.values()) and tuple(batch["observation.state"].shape) == (4, 36)
          and tuple(batch["action"].shape) == (4, 8) and data.num_episodes == n)
    steps = [read_meta(p)["steps"] for p in episode_dirs(collected)]
    return dict(task=task, condition=cond, episodes=data.num_episodes, frames=len(data), mean_steps=sum(steps) / len(steps),
                cameras=len(shapes), state=tuple(batch["observation.state"].shape)[1],
                action=tuple(batch["action"].shape)[1], collect_s=round(t1 - t0, 1), export_s=round(t2 - t1, 1),
                batch_ok=ok)


def main() -> None:
    import pandas as pd

    from roboreel.tasks import TASKS

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=5)
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--tasks", nargs="*", default=TASKS.names())
    ap.add_argument("--root", type=Path, default=Path("/tmp/roboreel-paired"))
    ap.add_argument("--out", type=Path, default=REPO / "results/paired_data")
    args = ap.parse_args()
    rows = []
    for task in args.tasks:
        for distract in (False, True):
            rows.append(check_pair(task, distract, args.n, args.size, args.root))
            print(rows[-1], flush=True)
    text = pd.DataFrame(rows).to_string(index=False)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "report.md").write_text(
        f"# Paired robot data, end to end ({args.n} per task and condition, {args.size}x{args.size})\n\n"
        f"Collected, exported to LeRobot, reloaded offline, one DataLoader batch of 4.\n\n```\n{text}\n```\n")
    print(text)


if __name__ == "__main__":
    main()
