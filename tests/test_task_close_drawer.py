"""close_drawer's success predicate on hand-placed states, restored starts, and its oracle."""

from __future__ import annotations

import pytest
import torch

from roboreel.tasks import make_env


def _set_opening(env, opening):
    base = env.unwrapped
    qpos = base.cabinet.get_qpos().clone()
    qpos[0, base._drawer_q_index] = opening
    base.cabinet.set_qpos(qpos)
    return base.evaluate()


@pytest.fixture
def env():
    env = make_env("close_drawer")
    yield env
    env.close()


def test_pushed_in_60_percent_succeeds_and_40_percent_does_not(env):
    env.reset(seed=0)
    start = float(env.unwrapped.initial_opening[0])
    assert start > 0.1
    info = _set_opening(env, 0.4 * start)
    assert bool(info["success"]) and abs(float(info["drawer_closed_frac"]) - 0.6) < 1e-4
    info = _set_opening(env, 0.6 * start)
    assert not bool(info["success"]) and abs(float(info["drawer_closed_frac"]) - 0.4) < 1e-4
    assert not bool(_set_opening(env, start)["success"])


def test_close_fraction_is_a_config_value():
    env = make_env("close_drawer", env_kwargs={"close_fraction": 0.7})
    env.reset(seed=0)
    assert not bool(_set_opening(env, 0.4 * float(env.unwrapped.initial_opening[0]))["success"])
    env.close()


def test_a_restored_start_measures_against_its_own_opening(env):
    base = env.unwrapped
    env.reset(seed=3, options=dict(reconfigure=True))
    want = float(base.initial_opening[0])
    state = base.get_state_dict()
    env.reset(seed=4, options=dict(reconfigure=True))
    assert abs(float(base.initial_opening[0]) - want) > 1e-3  # another seed, another opening
    options = dict(reconfigure=True, reset_to_env_states=dict(env_states=state))
    _, info = env.reset(seed=3, options=options)
    assert abs(float(base.initial_opening[0]) - want) < 1e-6
    assert float(info["drawer_closed_frac"][0]) == pytest.approx(0.0, abs=1e-5)
    assert torch.allclose(info["drawer_initial_opening"], base.initial_opening)


def test_pitched_hand_tilts_its_fingers_towards_the_push_by_the_angle():
    import numpy as np
    from transforms3d.quaternions import quat2mat

    from roboreel.oracles.articulated import fingertips_lead, top_down_q

    for push in (np.array([1.0, 0.0, 0.0]), np.array([-0.5, np.sqrt(3) / 2, 0.0])):
        fingers = quat2mat(fingertips_lead(top_down_q(-push), push, 45.0))[:, 2]
        assert fingers @ push == pytest.approx(np.sin(np.pi / 4))
        assert fingers[2] == pytest.approx(-np.cos(np.pi / 4))


@pytest.mark.parametrize("distract", [False, True])
def test_oracle_shuts_the_drawer_to_its_stop_under_strict(distract):
    """Pointing straight down, the hand's camera met the cabinet front 3.3 cm short of the stop."""
    from roboreel.banks.bank import EvaluationBank, restore
    from roboreel.oracles import SOLVERS, PandaPlanner, run_solver

    env = make_env("close_drawer", distract=distract, criterion="strict")
    bank, planner = EvaluationBank("close_drawer", distract), PandaPlanner(env.unwrapped)
    for i in (0, 1):
        restore(env, bank.entry(i))
        assert run_solver(env, SOLVERS.get("close_drawer"), planner)["success"], i
        stop = float(env.unwrapped.drawer_joint.limits[0][0])
        assert float(env.unwrapped.drawer_opening()[0]) - stop < 0.005
    env.close()
