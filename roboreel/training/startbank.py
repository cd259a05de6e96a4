"""The overfitting check's bank: the start states of collected training trajectories.

    python -m roboreel.training.startbank <collected dir> <out dir> [n=10]
    python -m roboreel.training.startbank demos <human root> <task> <condition> <out dir> [n=10]
    python run.py suite=ND task=pick_cube policy=vid2robot_cpu bank.data_dir=<out dir> eval.rollouts=10 ...

A policy trained on N trajectories should at least redo them from their own starts; the
evaluation bank cannot ask that (its seeds are disjoint from training's by design), so
this writes the first `n` episodes' recorded start states (row 0 of RecordEpisode's
``env_states``: the settled, restored start) in the bank format, or, for a policy trained on
demos alone (PointPolicy's keypoint tracks), the start of each demo's own seed (the state
its stand-in rollout began from), and `run.py` evaluates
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


def demo_start_entries(human_root: str | Path, task: str, condition: str, ids) -> list[BankEntry]:
    """The start states of stand-in demos `ids`: each demo's seed reset, as its rollout began."""
    from roboreel.banks.build import snapshot
    from roboreel.demos.dataset import DemoDataset
    from roboreel.tasks import make_env

    demos = DemoDataset(human_root, task, condition, split=list(ids), cameras=["front"])
    env = make_env(task, distract=condition == "WD")
    try:
        out = []
        for k, demo in enumerate(demos):
            if demo.meta.get("seed") is None:
                raise ValueError(f"{demo.path}: no seed in meta.json (only stand-in demos have a start to replay)")
            env.reset(seed=int(demo.meta["seed"]))
            entry = snapshot(env, int(demo.meta["seed"]))
            out.append(BankEntry(k, entry.seed, entry.state, entry.distractor_names))
        return out
    finally:
        env.close()


def write_bank(out: str | Path, task: str, distract: bool, entries: list[BankEntry], source: str) -> Path:
    """`entries` as a bank file in `out`, with its manifest row."""
    from roboreel.tasks import TASKS

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    key = bank_key(task, distract)
    path = out / f"{key}.npz"
    _write(path, entries)
    seeds = [e.seed for e in entries]
    _update_manifest(out, key, dict(task=task, distract=distract, file=path.name, entries=len(entries),
                                    attempted=len(entries), admitted=len(entries), env_version=TASKS.get(task).ENV_VERSION,
                                    source=source, seed_start=min(seeds), seed_end=max(seeds), sha256=sha256(path),
                                    created=dt.datetime.now(dt.UTC).isoformat(timespec="seconds")))
    return path


def write_start_bank(collected: str | Path, out: str | Path, n: int = 10) -> Path:
    """A bank of the first `n` collected episodes' starts in `out` (manifest included)."""

    episodes = episode_dirs(Path(collected))[:n]
    if len(episodes) < n:
        raise FileNotFoundError(f"{collected} holds {len(episodes)} collected episodes, {n} asked")
    meta0 = read_meta(episodes[0])
    return write_bank(out, meta0["task"], meta0["condition"] == "WD", [start_entry(i, e) for i, e in enumerate(episodes)],
                      f"training starts of {collected}")


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if "=" not in a]
    opts = dict(a.split("=", 1) for a in sys.argv[1:] if "=" in a)
    n = int(opts.get("n", 10))
    if len(args) == 5 and args[0] == "demos":
        _, root, task, condition, out = args
        entries = demo_start_entries(root, task, condition, range(n))
        print(write_bank(out, task, condition == "WD", entries, f"demo starts of {root}/{task}/{condition}"))
    elif len(args) == 2:
        print(write_start_bank(args[0], args[1], n))
    else:
        raise SystemExit(__doc__)
