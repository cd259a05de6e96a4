"""Bank entries the oracle once failed under strict, solved by the revised solvers (issue 11).

Every shipped bank entry must be solved under strict (`results/bank_verify`); these are the
ones that were not, replayed from the shipped banks with the live solvers.
"""

from __future__ import annotations

import numpy as np
import pytest

from roboreel.banks.bank import EvaluationBank, restore
from roboreel.oracles import SOLVERS, PandaPlanner, run_solver
from roboreel.oracles.bowl_in_plate import clear_of_neighbours, rim_candidates
from roboreel.tasks import make_env


def _replay(task: str, index: int, distract: bool = False):
    env = make_env(task, distract=distract, criterion="strict")
    restore(env, EvaluationBank(task, distract).entry(index))
    return env


@pytest.mark.parametrize("task, index, why", [
    ("open_lid", 181, "a straight transport down from the lift knocked the pot off the table"),
    ("bowl_in_plate", 182, "the outer finger landed on the plate's rim and dragged the plate 5 cm"),
    ("stack_cups", 194, "the light-blue cup, slid 7 mm in the hand, caught the red rim and the stack toppled"),
])
def test_oracle_solves_the_entry_under_strict(task, index, why):
    env = _replay(task, index)
    try:
        result = run_solver(env, SOLVERS.get(task), PandaPlanner(env.unwrapped))
        assert result["success"], f"{task} ND entry {index} unsolved again ({why}): {result}"
        assert SOLVERS.get(task).revision >= 2
    finally:
        env.close()


def test_rim_grasps_facing_a_close_plate_are_left_out():
    env = _replay("bowl_in_plate", 182)  # the plate 2.1 cm beyond the bowl's rim
    try:
        u = env.unwrapped
        bowl, extra = u.bowl.pose.sp, u.bowl_spec.extra
        rim = rim_candidates(bowl.p, bowl.p[2] - u.bowl_spec.rest_z, extra["radius"],
                             extra["radius"] - extra["inner_radius"], extra["rim_height"], 0.03)
        to_plate = u.plate.pose.sp.p[:2] - bowl.p[:2]
        facing = lambda g: g.closing[:2] @ to_plate / np.linalg.norm(to_plate)  # noqa: E731
        kept = clear_of_neighbours(u, rim)
        assert 0 < len(kept) < len(rim)
        assert max(map(facing, rim)) > 0.9 and max(map(facing, kept)) < 0.9
    finally:
        env.close()
