"""Benchmark: env steps/s with ManiSkill's `Panda.is_grasping` and with the force-first check.

Every task whose success asks whether the hand holds something (seven of the ten) calls
`agent.is_grasping` on each step. `roboreel.tasks.robot.ForceFirstGraspCheck` reads the
contact forces first, in one pass, applies ManiSkill's angle test to them where both fingers
push, and reads the contacts once per `evaluate` for every object asked (same answers:
tests/test_task_pick_cube.py). Three variants: ManiSkill's method; "force-first" as it was
until session 22 (ManiSkill's method wherever both fingers push, contacts read per object);
"now". Per task: state-only steps/s of a random arm (the same seeded actions; it seldom
grasps) and of the task's oracle replayed (its actions recorded once, then replayed from the
same reset: the hand holds objects for much of it), in alternating blocks in one process so
that the machine's drift falls on all; CPU time of the process, torch at one thread. Prints
figures; asserts nothing.

    python scripts/bench_grasp.py [--steps 100] [--blocks 4] [--tasks pick_cube stack_cups ...]
"""

from __future__ import annotations

import argparse
import os
import time

import torch

os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")
TASKS = ("pick_cube", "push_cube", "open_lid", "bowl_in_plate", "stack_cups", "toys_in_basket", "empty_basket")


def block(env, actions, seed: int = 0) -> float:
    """CPU seconds of this process for the given steps after one reset (not timed): CPU time, not
    wall time, so that a machine busy with other jobs does not move it much (torch at one thread)."""
    env.reset(seed=seed)
    t0 = time.process_time()
    for a in actions:
        env.step(a)
    return time.process_time() - t0


def oracle_actions(env, task: str, seed: int, limit: int) -> list:
    """The task oracle's first `limit` actions from `reset(seed)`, recorded as it runs."""
    from roboreel.oracles import SOLVERS, PandaPlanner, run_solver

    env.reset(seed=seed)
    actions, step = [], env.step

    def recording(action):
        actions.append(action.copy())
        return step(action)

    env.step = recording
    try:
        run_solver(env, SOLVERS.get(task), PandaPlanner(env.unwrapped))
    finally:
        del env.step
    return actions[:limit]


def variants() -> dict:
    """name -> (is_grasping, contacts_held) set on `ForceFirstGraspCheck` for that variant."""
    import contextlib

    from mani_skill.agents.robots.panda.panda import Panda

    from roboreel.tasks.robot import ForceFirstGraspCheck as F

    def until_s22(self, object, min_force=0.5, max_angle=85):  # noqa: A002
        left, right = self._finger_forces(object)
        pushed = (torch.linalg.norm(left, axis=1) >= min_force) & (torch.linalg.norm(right, axis=1) >= min_force)
        return pushed if not bool(pushed.any()) else Panda.is_grasping(self, object, min_force, max_angle)

    def none(self):
        return contextlib.nullcontext()

    return {"maniskill": (Panda.is_grasping, none), "force-first": (until_s22, none),
            "now": (F.is_grasping, F.contacts_held)}


def rates(env, actions, blocks: int, seed: int) -> dict:
    """Steps/s of each variant over `blocks` blocks each, in a rotating order."""
    from roboreel.tasks.robot import ForceFirstGraspCheck as F

    kept, todo = (F.is_grasping, F.contacts_held), variants()
    names, seconds = list(todo), dict.fromkeys(todo, 0.0)
    block(env, actions[:2], seed)  # one-off costs
    try:
        for b in range(blocks * len(names)):
            name = names[(b + b // len(names)) % len(names)]
            F.is_grasping, F.contacts_held = todo[name]
            seconds[name] += block(env, actions, seed)
    finally:
        F.is_grasping, F.contacts_held = kept
    return {k: blocks * len(actions) / v for k, v in seconds.items()}


def main() -> None:
    from roboreel.tasks import make_env

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--blocks", type=int, default=4)
    ap.add_argument("--oracle-steps", type=int, default=300, help="the oracle's first steps replayed")
    ap.add_argument("--tasks", nargs="*", default=list(TASKS))
    args = ap.parse_args()
    torch.set_num_threads(1)
    print(f"{'task':<16}{'arm':<8}{'steps':>6}{'maniskill':>11}{'force-first':>13}{'now':>8}"
          f"{'now / maniskill':>17}{'now / force-first':>19}   (state-only steps per CPU second)")
    for task in args.tasks:
        env = make_env(task, max_episode_steps=10_000)
        env.action_space.seed(0)
        arms = {"random": ([env.action_space.sample() for _ in range(args.steps)], 0),
                "oracle": (oracle_actions(env, task, 5_000_000, args.oracle_steps), 5_000_000)}
        for arm, (actions, seed) in arms.items():
            r = rates(env, actions, args.blocks, seed)
            print(f"{task:<16}{arm:<8}{len(actions):>6}{r['maniskill']:>11.1f}{r['force-first']:>13.1f}{r['now']:>8.1f}"
                  f"{r['now'] / r['maniskill']:>16.2f}x{r['now'] / r['force-first']:>18.2f}x")
        env.close()


if __name__ == "__main__":
    main()
