"""Building an evaluation bank: resumable, oracle-filtered, appended entry by entry.

For seed j = BANK_SEED_START, BANK_SEED_START + 1, ...: reset with that seed (rebuilding
the scene), let the physics settle with the robot holding its rest pose, snapshot the
state, restore it exactly as evaluation will, and run the task's oracle from there. Only
a solved state is admitted. The bank file and the manifest are rewritten atomically
after every admitted entry, so a build can be stopped at any time and restarted.
"""

from __future__ import annotations

import datetime as dt
import fcntl
import json
import os
import time
from pathlib import Path

import numpy as np

from roboreel.banks.bank import (
    DATA_DIR,
    MANIFEST,
    BankEntry,
    bank_distractor_version,
    bank_key,
    read_manifest,
    restore,
    sha256,
)
from roboreel.seeds import BANK_SEED_START
from roboreel.tasks.distractors import DISTRACTOR_VERSION

SETTLE_STEPS = 10  # a third of a second at 30 Hz: objects dropped at rest height stop moving


def settle(env, steps: int = SETTLE_STEPS) -> None:
    """Step the env holding the robot's current joint targets with the gripper open."""
    qpos = env.unwrapped.agent.robot.get_qpos()[0, :7].cpu().numpy()
    action = np.hstack([qpos, 1.0]).astype(np.float32)
    for _ in range(steps):
        env.step(action)


def snapshot(env, seed: int) -> BankEntry:
    """The settled state of a freshly reset env as a bank entry (numpy, float32)."""
    state = env.unwrapped.get_state_dict()
    flat = {f"{group}/{name}": t[0].cpu().numpy().astype(np.float32)
            for group, items in state.items() if group in ("actors", "articulations")
            for name, t in items.items()}
    return BankEntry(-1, seed, flat, list(getattr(env.unwrapped, "distractor_names", [])))


def attempt(env, seed: int, solve_once) -> tuple[BankEntry | None, dict]:
    """Reset, settle, snapshot, restore and solve.

    Returns the entry if the oracle succeeded, and the attempt's row for the attempts log
    (outcome, oracle steps, solve seconds, failure reason).
    """
    from roboreel.tasks.base import LayoutError

    try:
        env.reset(seed=seed, options=dict(reconfigure=True))
    except LayoutError:
        # This seed has no valid layout: rejected like an unsolved one, never solved.
        return None, dict(seed=seed, outcome="no_layout", steps=0, solve_s=0.0, reason="")
    settle(env)
    entry = snapshot(env, seed)
    restore(env, entry)
    t0 = time.perf_counter()
    res = solve_once(env)
    row = dict(seed=seed, outcome="admitted" if res["success"] else "unsolved", steps=res["steps"],
               solve_s=round(time.perf_counter() - t0, 3), reason=(res.get("reason") or "")[:200])
    return (entry if res["success"] else None), row


def attempts_path(data_dir: Path, key: str) -> Path:
    """The per-attempt log of a bank build: every seed tried, solved or not (the oracle report reads it)."""
    return data_dir / f"{key}.attempts.csv"


def _log_attempt(path: Path, row: dict) -> None:
    import csv

    new = not path.exists()
    with open(path, "a", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(row))
        if new:
            writer.writeheader()
        writer.writerow(row)


def _trim_log(path: Path, next_seed: int) -> None:
    """Drop logged attempts from `next_seed` on: a build killed after logging a seed but before
    recording it retries that seed, and the log must still hold each seed once."""
    if not path.exists():
        return
    lines = path.read_text().splitlines(keepends=True)
    kept = lines[:1] + [x for x in lines[1:] if x.strip() and int(x.split(",", 1)[0]) < next_seed]
    if len(kept) != len(lines):
        path.write_text("".join(kept))


def _load_existing(path: Path) -> list[BankEntry]:
    if not path.exists():
        return []
    arrays = dict(np.load(path, allow_pickle=False))
    out = []
    for i, seed in enumerate(arrays["seeds"]):
        state = {k[6:]: v[i] for k, v in arrays.items() if k.startswith("state:") and not np.isnan(v[i]).any()}
        names = str(arrays["distractors"][i])
        out.append(BankEntry(i, int(seed), state, names.split(",") if names else []))
    return out


def _write(path: Path, entries: list[BankEntry]) -> None:
    keys = sorted({k for e in entries for k in e.state})
    arrays = {"seeds": np.array([e.seed for e in entries], dtype=np.int64),
              "distractors": np.array([",".join(e.distractor_names) for e in entries])}
    for k in keys:
        dim = next(e.state[k].shape[0] for e in entries if k in e.state)
        arrays[f"state:{k}"] = np.stack([e.state.get(k, np.full(dim, np.nan, np.float32)) for e in entries])
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, path)


def _update_manifest(data_dir: Path, key: str, meta: dict) -> None:
    # Several builders (one per core) share the manifest: read-modify-write under a lock.
    with open(data_dir / (MANIFEST + ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        manifest = read_manifest(data_dir)
        manifest[key] = meta
        tmp = data_dir / f"{MANIFEST}.{os.getpid()}.tmp"
        tmp.write_text(json.dumps(dict(sorted(manifest.items())), indent=2) + "\n")
        os.replace(tmp, data_dir / MANIFEST)


def stale_reason(meta: dict, version: int, distract: bool) -> str:
    """Why a bank no longer matches the code, or "" when it does."""
    if meta.get("env_version") != version:
        return f"made for env version {meta.get('env_version')}, the task is at {version}"
    if distract and bank_distractor_version(meta) != DISTRACTOR_VERSION:
        return f"made with distractor placement {bank_distractor_version(meta)}, the code is at {DISTRACTOR_VERSION}"
    return ""


def build_bank(task: str, distract: bool, size: int = 300, data_dir: Path | None = None,
               fresh: bool = False, max_attempts: int | None = None, log=print) -> dict:
    """Grow the bank of (task, distract) to `size` admitted entries, resuming where it stopped.

    Returns the bank's manifest entry.
    """
    if int(size) < 1:
        raise ValueError(f"size={size}: a bank holds at least 1 entry (the protocol reads 60: 3 runs x 20 rollouts; "
                         "the shipped banks hold 300)")
    import mani_skill

    from roboreel.oracles import SOLVERS, PandaPlanner, run_solver
    from roboreel.tasks import TASKS, make_env

    data_dir = Path(data_dir or DATA_DIR)
    data_dir.mkdir(parents=True, exist_ok=True)
    key = bank_key(task, distract)
    path = data_dir / f"{key}.npz"
    version = TASKS.get(task).ENV_VERSION
    meta = read_manifest(data_dir).get(key)
    stale = meta is not None and stale_reason(meta, version, distract)
    if fresh or stale or meta is None:
        if stale and not fresh:
            raise RuntimeError(f"bank {key} is stale ({stale}): pass fresh=true to rebuild it from scratch")
        path.unlink(missing_ok=True)
        attempts_path(data_dir, key).unlink(missing_ok=True)
        entries, attempted = [], 0
    else:
        entries, attempted = _load_existing(path), int(meta["attempted"])
        # A build killed between writing the bank and the manifest admitted one more entry
        # than the manifest says: the file is the truth, and its seed tells how far it got.
        if entries and entries[-1].seed >= BANK_SEED_START + attempted:
            attempted = entries[-1].seed - BANK_SEED_START + 1
        _trim_log(attempts_path(data_dir, key), BANK_SEED_START + attempted)
    env = make_env(task, distract=distract)
    solver = SOLVERS.get(task)

    def solve_once(e):
        return run_solver(e, solver, PandaPlanner(e.unwrapped))

    t0, limit = time.time(), max_attempts or 20 * size
    while len(entries) < size and attempted < limit:
        seed = BANK_SEED_START + attempted
        entry, row = attempt(env, seed, solve_once)
        _log_attempt(attempts_path(data_dir, key), row)
        attempted += 1
        if entry is not None:
            entries.append(entry)
            _write(path, entries)
        meta = dict(task=task, distract=bool(distract), file=path.name, entries=len(entries),
                    attempted=attempted, admitted=len(entries), env_version=version,
                    **({"distractor_version": DISTRACTOR_VERSION} if distract else {}),
                    mani_skill=mani_skill.__version__, seed_start=BANK_SEED_START,
                    seed_end=BANK_SEED_START + attempted - 1, sha256=sha256(path) if path.exists() else None,
                    created=dt.datetime.now(dt.UTC).isoformat(timespec="seconds"))
        _update_manifest(data_dir, key, meta)
        if attempted % 10 == 0 or len(entries) == size:
            log(f"[bank {key}] {len(entries)}/{size} admitted, {attempted} attempted, {time.time() - t0:.0f}s")
    env.close()
    return meta


def _same_entry(a: BankEntry, b: BankEntry) -> bool:
    return (a.seed, a.distractor_names, sorted(a.state)) == (b.seed, b.distractor_names, sorted(b.state)) and all(
        np.array_equal(a.state[k], b.state[k]) for k in a.state)


def relog_bank(task: str, distract: bool, data_dir: Path | None = None, log=print) -> dict:
    """Write the attempts log of the seeds a bank was built from before its log was kept.

    Each seed from BANK_SEED_START to the first logged one (the bank's last seed when it has
    no log) is attempted again exactly as the builder does (reset, settle, snapshot, restore,
    oracle), and its row is logged with `source` saying so. The bank itself is never changed.
    A seed in the bank must give the same entry, bit for bit, and be solved again (else it is
    in `disagree`). A seed the build did not admit that today's oracle solves is logged
    `not_admitted` (in `newly_solved`): its plan changed since, or timed out then.
    """
    import datetime as _dt

    import pandas as pd

    from roboreel.banks.bank import EvaluationBank
    from roboreel.oracles import SOLVERS, PandaPlanner, run_solver, solver_revision
    from roboreel.tasks import make_env

    data_dir = Path(data_dir or DATA_DIR)
    bank, key = EvaluationBank(task, distract, data_dir=data_dir), bank_key(task, distract)
    path = attempts_path(data_dir, key)
    old = pd.read_csv(path, dtype={"reason": str}, keep_default_na=False) if path.exists() else None
    stop = int(old.seed.min()) if old is not None and len(old) else bank.entry(len(bank) - 1).seed + 1
    in_bank = {e.seed: e for e in map(bank.entry, range(len(bank))) if e.seed < stop}
    env, solver = make_env(task, distract=distract), SOLVERS.get(task)
    source = f"relog {_dt.date.today().isoformat()} (solver revision {solver_revision(task)})"
    rows, disagree, newly, t0 = [], [], [], time.time()
    for seed in range(BANK_SEED_START, stop):
        entry, row = attempt(env, seed, lambda e: run_solver(e, solver, PandaPlanner(e.unwrapped)))
        banked = in_bank.get(seed)
        if banked is not None and (entry is None or not _same_entry(entry, banked)):
            disagree.append(seed)
            row["reason"] = ("in the bank, " + ("unsolved today" if entry is None else "a different state today")
                             + (f": {row['reason']}" if row["reason"] else ""))[:200]
        elif banked is None and entry is not None:
            newly.append(seed)
            row |= dict(outcome="not_admitted", reason="solved by today's oracle; not admitted when the bank was built")
        rows.append(row | dict(source=source))
        if len(rows) % 20 == 0:
            log(f"[relog {key}] {len(rows)}/{stop - BANK_SEED_START} seeds, {len(disagree)} disagree, "
                f"{len(newly)} newly solved, {time.time() - t0:.0f}s")
    env.close()
    frame = pd.DataFrame(rows)
    if old is not None:
        frame = pd.concat([frame, old.assign(source=old.get("source", "build"))], ignore_index=True)
    tmp = path.with_name(path.name + ".tmp")
    frame.sort_values("seed", kind="stable").to_csv(tmp, index=False)
    os.replace(tmp, path)
    return dict(key=key, relogged=len(rows), in_bank=len(in_bank), disagree=disagree, newly_solved=newly)
