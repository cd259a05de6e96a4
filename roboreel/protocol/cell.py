"""A run's plan: which bank entry and which demonstration each rollout gets (SPEC section 6).

Rollout i of run k starts from bank entry `20k + i` and is shown evaluation video
`80 + (i mod 20)`: the same 20 videos in every run, paired with different starts.
"""

from __future__ import annotations

from dataclasses import dataclass

from roboreel.banks.bank import entry_index

EVAL_DEMO_START, EVAL_DEMOS = 80, 20


@dataclass(frozen=True)
class RolloutSpec:
    """One planned rollout."""

    run: int
    rollout: int
    bank_entry: int
    demo_id: int | None


def run_plan(run: int, rollouts: int, runs: int, with_demos: bool) -> list[RolloutSpec]:
    """The rollouts of evaluation run `run`."""
    if run < 0 or rollouts < 1:
        raise ValueError(f"eval.run must be >= 0 and eval.rollouts >= 1 (got run={run}, rollouts={rollouts})")
    return [
        RolloutSpec(run, i, entry_index(run, i, rollouts, runs),
                    EVAL_DEMO_START + (i % EVAL_DEMOS) if with_demos else None)
        for i in range(rollouts)
    ]
