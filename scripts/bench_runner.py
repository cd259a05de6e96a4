"""Benchmark: the runner's overhead over a bare ManiSkill loop, and the cost of exact replay.

Both loops step the same env (pick_cube, state-only, no rendering) from the same restored
bank entries with the same actions (the random policy's, seeded per entry); the runner
adds the policy call, the 36-d observation, the record and its fsync. Prints figures
side by side; asserts nothing (timings belong in a benchmark, not in tests).

    python scripts/bench_runner.py [--rollouts 20] [--steps 280]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")
REPO = Path(__file__).resolve().parents[1]


def compose(*overrides):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from roboreel.config import register_configs

    register_configs()
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        return hydra_compose("config", overrides=list(overrides))


def time_runner(rollouts: int, steps: int, results_dir: str) -> tuple[float, int, object]:
    from roboreel.protocol.session import RunSession

    cfg = compose("suite=PD", "suite.setting=clean", "policy=random", f"eval.rollouts={rollouts}",
                  f"task.max_episode_steps={steps}", "eval.progress_bar=false", f"results_dir={results_dir}")
    session = RunSession(cfg)
    t0 = time.perf_counter()
    session.execute()
    elapsed = time.perf_counter() - t0
    n_steps = sum(r["steps"] for r in session.records.records)
    return elapsed, n_steps, session


def time_bare(session, rollouts: int) -> tuple[float, int]:
    from roboreel.banks import restore

    env, bank, space = session.env, session.bank, session.env.action_space
    t0, n_steps = time.perf_counter(), 0
    for i in range(rollouts):
        entry = bank.entry(i)
        restore(env, entry)
        rng = np.random.default_rng(entry.seed)
        while True:
            action = rng.uniform(space.low, space.high, size=(1, 8)).astype(np.float32)[0]
            _, _, terminated, truncated, _ = env.step(action)
            n_steps += 1
            if terminated or truncated:
                break
    return time.perf_counter() - t0, n_steps


def time_resets(session, n: int = 20) -> tuple[float, float]:
    from roboreel.banks import restore

    env, bank = session.env, session.bank
    t0 = time.perf_counter()
    for i in range(n):
        restore(env, bank.entry(i))
    exact = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    for i in range(n):
        env.reset(seed=i)
    plain = (time.perf_counter() - t0) / n
    return exact, plain


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rollouts", type=int, default=20)
    ap.add_argument("--steps", type=int, default=280)
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    runner_t, bare_t = [], []
    for k in range(args.repeats):
        with tempfile.TemporaryDirectory() as tmp:
            t_run, n_run, session = time_runner(args.rollouts, args.steps, tmp)
            t_bare, n_bare = time_bare(session, args.rollouts)
            assert n_run == n_bare, (n_run, n_bare)  # same episodes, same lengths
            runner_t.append(t_run)
            bare_t.append(t_bare)
            if k == args.repeats - 1:
                exact, plain = time_resets(session)
            session.close()
    t_run, t_bare = min(runner_t), min(bare_t)
    print(f"pick_cube, state-only random policy, {args.rollouts} rollouts x {n_run // args.rollouts} steps (best of {args.repeats})")
    print(f"{'':28s}{'runner':>10s}{'bare loop':>12s}{'ratio':>8s}")
    print(f"{'wall time (s)':28s}{t_run:10.3f}{t_bare:12.3f}{t_run / t_bare:8.3f}")
    print(f"{'env steps / s':28s}{n_run / t_run:10.1f}{n_bare / t_bare:12.1f}")
    print(f"{'per rollout (ms)':28s}{1e3 * t_run / args.rollouts:10.1f}{1e3 * t_bare / args.rollouts:12.1f}")
    print(f"overhead ratio runner / bare: {t_run / t_bare:.3f} (target <= 1.05)")
    print(f"exact-replay restore (reconfigure + set_state): {1e3 * exact:.1f} ms per rollout; "
          f"plain reset(seed): {1e3 * plain:.1f} ms; extra cost {1e3 * (exact - plain):.1f} ms "
          f"= {100 * (exact - plain) / (t_bare / args.rollouts):.1f}% of a bare rollout")


if __name__ == "__main__":
    main()
