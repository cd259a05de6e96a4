"""The overfitting check's bank: the start states of collected training trajectories.

    python -m roboreel.training.startbank <collected dir> <out dir> [n=10]
    python run.py suite=ND task=pick_cube policy=vid2robot_cpu bank.data_dir=<out dir> eval.rollouts=10 ...

A policy trained on N trajectories should at least redo them from their own starts; the
evaluation bank cannot ask that (its seeds are disjoint from training's by design), so
this writes the first `n` episodes' recorded start states (row 0 of RecordEpisode's
``env_states``: the settled, restored start) in the bank format, and `run.py` evaluates
on it with `bank.data_dir`. Its records name this bank's sha256, never a shipped one's.
"""

from __future__ import annotations

import datetime as dt
import sys
from pathlib import Path

import numpy as np

from roboreel.banks.bank import BankEntry, bank_key, sha256
from roboreel.banks.build import _update_manifest, _write
from roboreel.collect.record import episode_dirs, read_meta


def start_entry(index: int, episode: Path) -> BankEntry:
    import h5py

    meta = read_meta(episode)
    state = {}
    with h5py.File(episode / "trajectory.h5", "r") as f:
        for group in ("actors", "articulations"):
            for name, rows in f[f"traj_0/env_states/{group}"].items():
                state[f"{group}/{name}"] = np.asarray(rows[0], dtype=np.float32)
    return BankEntry(index, int(meta["seed"]), state, list(meta.get("distractors") or []))


def write_start_bank(collected: str | Path, out: str | Path, n: int = 10) -> Path:
    """A bank of the first `n` collected episodes' starts in `out` (manifest included)."""
    from roboreel.tasks import TASKS

    episodes = episode_dirs(Path(collected))[:n]
    if len(episodes) < n:
        raise FileNotFoundError(f"{collected} holds {len(episodes)} collected episodes, {n} asked")
    meta0 = read_meta(episodes[0])
    distract = meta0["condition"] == "WD"
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    key = bank_key(meta0["task"], distract)
    path = out / f"{key}.npz"
    _write(path, [start_entry(i, e) for i, e in enumerate(episodes)])
    seeds = [read_meta(e)["seed"] for e in episodes]
    _update_manifest(out, key, dict(task=meta0["task"], distract=distract, file=path.name, entries=n, attempted=n,
                                    admitted=n, env_version=TASKS.get(meta0["task"]).ENV_VERSION,
                                    source=f"training starts of {collected}", seed_start=min(seeds),
                                    seed_end=max(seeds), sha256=sha256(path),
                                    created=dt.datetime.now(dt.UTC).isoformat(timespec="seconds")))
    return path


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if "=" not in a]
    opts = dict(a.split("=", 1) for a in sys.argv[1:] if "=" in a)
    if len(args) != 2:
        raise SystemExit(__doc__)
    print(write_start_bank(args[0], args[1], int(opts.get("n", 10))))
