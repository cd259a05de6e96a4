"""The planner's random streams: an oracle plan depends on the state, not on what ran before."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from roboreel.banks import EvaluationBank, restore
from roboreel.oracles import SOLVERS, PandaPlanner, run_solver
from roboreel.oracles.planner import _native_rngs, seed_planning


def _fresh_ompl_draw(keep: list) -> float:
    """Construct an `ompl::RNG` (seeded from OMPL's seed generator, as a planner's are) and draw once."""
    _, ompl = _native_rngs()
    draw = ompl._ZN4ompl3RNG14halfNormalRealEddd
    draw.restype, draw.argtypes = ctypes.c_double, [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_double]
    buf = ctypes.create_string_buffer(1 << 20)  # larger than an RNG; kept alive, never destroyed
    keep.append(buf)
    ompl._ZN4ompl3RNGC1Ev(ctypes.cast(buf, ctypes.c_void_p))
    return draw(ctypes.cast(buf, ctypes.c_void_p), 0.0, 1.0, 3.0)


@pytest.fixture
def push_env_entry():
    from roboreel.tasks import make_env

    env = make_env("push_cube", distract=False)
    yield env, EvaluationBank("push_cube", False).entry(1)
    env.close()


def test_seed_planning_resets_ompl_seed_generator_even_after_use():
    keep: list = []
    _fresh_ompl_draw(keep)  # seeds have been generated: OMPL now warns that a new seed "will not" help
    seed_planning()
    first, second = _fresh_ompl_draw(keep), _fresh_ompl_draw(keep)
    seed_planning()
    assert _fresh_ompl_draw(keep) == first != second


def test_oracle_plan_does_not_depend_on_the_random_state_it_finds(push_env_entry):
    """Measured before seeding: push_cube entry 1 took one IK branch (144 steps) in a fresh
    process and the other (133 steps) once libc's `rand` had moved on."""
    env, entry = push_env_entry
    outcomes, planner = [], None
    for libc_seed in (1, 7):
        _native_rngs()[0].srand(libc_seed)  # as if other code had drawn from rand before
        restore(env, entry)
        planner = planner or PandaPlanner(env.unwrapped)
        result = run_solver(env, SOLVERS.get("push_cube"), planner)
        outcomes.append((result["success"], result["steps"], env.unwrapped.agent.robot.get_qpos()[0].numpy().copy()))
    (ok_a, steps_a, q_a), (ok_b, steps_b, q_b) = outcomes
    assert ok_a and ok_b and steps_a == steps_b
    np.testing.assert_array_equal(q_a, q_b)
