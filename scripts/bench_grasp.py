"""Benchmark: env steps/s with ManiSkill's `Panda.is_grasping` and with the force-first check.

Every task whose success asks whether the hand holds something (seven of the ten) calls
`agent.is_grasping` on each step. `roboreel.tasks.robot.ForceFirstGraspCheck` reads the
contact forces first, in one pass, and leaves the finger poses and contact angles to
ManiSkill's own method where both fingers push (same answers: tests/test_task_pick_cube.py).
Per task: state-only steps/s of a random arm (the same seeded actions) with each, in
alternating blocks in one process so that the machine's drift falls on both. Prints figures;
asserts nothing.

    python scripts/bench_grasp.py [--steps 100] [--blocks 4] [--tasks pick_cube stack_cups ...]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")
TASKS = ("pick_cube", "push_cube", "open_lid", "bowl_in_plate", "stack_cups", "toys_in_basket", "empty_basket")


def block(env, actions) -> float:
    """Seconds for one reset and the given steps."""
    env.reset(seed=0)
    t0 = time.perf_counter()
    for a in actions:
        env.step(a)
    return time.perf_counter() - t0


def main() -> None:
    from mani_skill.agents.robots.panda.panda import Panda

    from roboreel.tasks import make_env
    from roboreel.tasks.robot import ForceFirstGraspCheck

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--blocks", type=int, default=4)
    ap.add_argument("--tasks", nargs="*", default=list(TASKS))
    args = ap.parse_args()
    force_first = ForceFirstGraspCheck.is_grasping
    checks = {"maniskill": Panda.is_grasping, "force-first": force_first}
    print(f"{'task':<16} {'maniskill':>10} {'force-first':>12} {'speed-up':>9}   (state-only steps/s, random arm)")
    for task in args.tasks:
        env = make_env(task, max_episode_steps=10_000)
        env.action_space.seed(0)
        actions = [env.action_space.sample() for _ in range(args.steps)]
        block(env, actions[:2])  # one-off costs
        seconds = {name: 0.0 for name in checks}
        for b in range(2 * args.blocks):
            name = list(checks)[(b + b // 2) % 2]  # ABBA order
            ForceFirstGraspCheck.is_grasping = checks[name]
            seconds[name] += block(env, actions)
        ForceFirstGraspCheck.is_grasping = force_first
        env.close()
        rate = {k: args.blocks * args.steps / v for k, v in seconds.items()}
        print(f"{task:<16} {rate['maniskill']:>10.1f} {rate['force-first']:>12.1f} "
              f"{rate['force-first'] / rate['maniskill']:>8.2f}x")


if __name__ == "__main__":
    main()
