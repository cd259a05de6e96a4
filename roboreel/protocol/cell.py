"""A run's plan: which bank entry and which demonstration each rollout gets (SPEC section 6).

Rollout i of run k starts from bank entry `20k + i` (beyond 20 rollouts: from the bank's
top, see `entry_index`) and is shown evaluation video `80 + (i mod 20)`: the same 20
videos in every run, paired with different starts. The demo ablations (`eval.demo`) keep
that plan and change only what is shown: `shuffled`, the same video id of another task
(the other tasks of the pool in turn: `eval.demo_pool`, see `roboreel.protocol.visuals`);
`blank`, a black video as long as the paired one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from roboreel.banks.bank import entry_index

EVAL_DEMO_START, EVAL_DEMOS = 80, 20
DEMO_MODES = ("paired", "shuffled", "blank")


@dataclass(frozen=True)
class RolloutSpec:
    """One planned rollout; `demo_task` is the task whose video it is shown (None: its own)."""

    run: int
    rollout: int
    bank_entry: int
    demo_id: int | None
    demo_task: str | None = None
    demo_mode: str = "paired"


def check_demo_mode(mode: str) -> str:
    if mode not in DEMO_MODES:
        raise ValueError(f"unknown eval.demo={mode!r}; known: {', '.join(DEMO_MODES)}")
    return mode


def shuffled_task(task: str, tasks: Sequence[str], run: int, rollout: int) -> str:
    """The other task whose video rollout `rollout` of run `run` is shown: each in turn."""
    others = sorted(t for t in tasks if t != task)
    if not others:
        raise ValueError(f"eval.demo=shuffled needs another task than {task} to take videos from (the pool holds "
                         f"{sorted(set(tasks))}); name them with eval.demo_pool=[...] or benchmark_tasks")
    return others[(run * EVAL_DEMOS + rollout) % len(others)]


def shown_task(spec: RolloutSpec, task: str) -> str | None:
    """The task whose video rollout `spec` of `task` is shown: another's (shuffled), its own (paired),
    or None (no video in the suite, or a blank one: it shows no task)."""
    if spec.demo_id is None or spec.demo_mode == "blank":
        return None
    return spec.demo_task or task


def run_plan(run: int, rollouts: int, runs: int, with_demos: bool, bank_size: int | None = None,
             task: str | None = None, demo: str = "paired", tasks: Sequence[str] = ()) -> list[RolloutSpec]:
    """The rollouts of evaluation run `run` (entries owned by (run, rollout), see `entry_index`)."""
    if run < 0 or rollouts < 1:
        raise ValueError(f"eval.run must be >= 0 and eval.rollouts >= 1 (got run={run}, rollouts={rollouts})")
    check_demo_mode(demo)
    plan = []
    for i in range(rollouts):
        demo_id = EVAL_DEMO_START + (i % EVAL_DEMOS) if with_demos else None
        demo_task = shuffled_task(task, tasks, run, i) if with_demos and demo == "shuffled" else None
        plan.append(RolloutSpec(run, i, entry_index(run, i, rollouts, runs, bank_size), demo_id, demo_task,
                                demo if with_demos else "paired"))
    return plan


def demo_keys(plan: Sequence[RolloutSpec], task: str) -> dict[str, list[int]]:
    """Task -> the demo ids the plan shows from it (a shuffled run shows other tasks' videos)."""
    keys: dict[str, set[int]] = {}
    for s in plan:
        if s.demo_id is not None:
            keys.setdefault(s.demo_task or task, set()).add(s.demo_id)
    return {t: sorted(ids) for t, ids in sorted(keys.items())}
