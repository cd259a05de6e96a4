"""Benchmark: env steps/s per task, state-only and with two 224x224 cameras, on this machine.

Columns: no rendering; front + hand cameras at 224x224 with the low-poly robot visuals
(the CPU default) and with the full meshes, and the speed-up between the two.
Prints figures; asserts nothing.

    python scripts/bench_envs.py [--steps 60] [--tasks pick_cube push_cube ...]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")


def steps_per_second(task: str, steps: int, **env_kwargs) -> float:
    from roboreel.tasks import make_env

    env = make_env(task, max_episode_steps=10_000, **env_kwargs)
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]
    env.step(actions[0])  # the first step pays one-off setup costs
    t0 = time.perf_counter()
    for a in actions:
        env.step(a)
    rate = steps / (time.perf_counter() - t0)
    env.close()
    return rate


def main() -> None:
    from roboreel.tasks import TASKS

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--tasks", nargs="*", default=TASKS.names())
    args = ap.parse_args()
    cams = dict(cameras=["front", "hand"], camera_width=224, camera_height=224)
    print(f"{'task':16s}{'state-only':>12s}{'2 cams lowpoly':>16s}{'2 cams full':>13s}{'speed-up':>10s}   (env steps/s)")
    for task in args.tasks:
        s = steps_per_second(task, args.steps * 5)
        low = steps_per_second(task, args.steps, robot_visuals="lowpoly", **cams)
        full = steps_per_second(task, args.steps, robot_visuals="original", **cams)
        print(f"{task:16s}{s:12.1f}{low:16.1f}{full:13.1f}{low / full:10.2f}", flush=True)


if __name__ == "__main__":
    main()
