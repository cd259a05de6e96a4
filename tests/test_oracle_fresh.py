"""Each task's oracle solves fresh seeds (never a bank's, a demo's or training data's): 4 of 5, under
the strict criterion (which implies the paper's)."""

from __future__ import annotations

import pytest

from roboreel.oracles import SOLVERS, PandaPlanner, run_solver
from roboreel.seeds import BANK_SEED_START, DEMO_SEED_START, SEED_RANGE, TRAIN_SEED_START
from roboreel.tasks import make_env
from roboreel.tasks.base import LayoutError

FRESH_START = 5_000_000  # outside every range of roboreel.seeds
# Measured here (5 seeds each, 2 cores shared with a table run): pick_cube, push_cube,
# press_toaster, close_drawer 14-19 s; open_lid 45, toys_in_drawer 74, bowl_in_plate 78,
# empty_basket 116, toys_in_basket 130, stack_cups 293 s. The long ones run with `make test-all`.
SLOW = ("bowl_in_plate", "empty_basket", "open_lid", "stack_cups", "toys_in_basket", "toys_in_drawer")
TASKS = [pytest.param(t, marks=pytest.mark.slow) if t in SLOW else t
         for t in ("bowl_in_plate", "close_drawer", "empty_basket", "open_lid", "pick_cube", "press_toaster",
                   "push_cube", "stack_cups", "toys_in_basket", "toys_in_drawer")]


def test_fresh_seeds_belong_to_no_range():
    for start in (BANK_SEED_START, DEMO_SEED_START, TRAIN_SEED_START):
        assert not start <= FRESH_START < start + SEED_RANGE


@pytest.mark.parametrize("task", TASKS)
def test_oracle_solves_four_of_five_fresh_seeds(task):
    env = make_env(task, criterion="strict")
    planner, results, seed = None, [], FRESH_START
    while len(results) < 5:
        try:
            env.reset(seed=seed, options=dict(reconfigure=True))
        except LayoutError:  # no valid layout: not a start, try the next seed
            seed += 1
            continue
        planner = planner or PandaPlanner(env.unwrapped)
        results.append(bool(run_solver(env, SOLVERS.get(task), planner)["success"]))
        seed += 1
    env.close()
    assert sum(results) >= 4, results
