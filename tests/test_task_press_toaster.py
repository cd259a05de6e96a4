"""press_toaster's success predicate on hand-placed lever positions, the spring, and its oracle."""

from __future__ import annotations

import numpy as np
import pytest

from roboreel.tasks import make_env


def _press_to(env, frac):
    base = env.unwrapped
    lo, hi = (float(v) for v in base.lever_joint.limits[0])
    qpos = base.toaster.get_qpos().clone()
    qpos[0, base._lever_q_index] = lo + frac * (hi - lo)
    base.toaster.set_qpos(qpos)
    return base.evaluate()


@pytest.fixture
def env():
    env = make_env("press_toaster")
    env.reset(seed=0)
    yield env
    env.close()


def test_lever_down_85_percent_succeeds_and_75_percent_does_not(env):
    assert not bool(env.unwrapped.evaluate()["success"])  # starts up
    info = _press_to(env, 0.85)
    assert bool(info["success"]) and float(info["lever_pressed_frac"]) == pytest.approx(0.85, abs=1e-4)
    assert float(info["lever_travel"]) == pytest.approx(0.85 * 0.06, abs=1e-4)
    assert not bool(_press_to(env, 0.75)["success"])


def test_press_fraction_is_a_config_value():
    env = make_env("press_toaster", env_kwargs={"press_fraction": 0.9})
    env.reset(seed=0)
    assert not bool(_press_to(env, 0.85)["success"])
    env.close()


def test_a_released_lever_springs_back_up(env):
    _press_to(env, 1.0)
    hold = np.hstack([env.unwrapped.agent.robot.get_qpos()[0, :7].numpy(), 1.0]).astype(np.float32)
    for _ in range(20):
        _, _, _, _, info = env.step(hold)
    assert float(info["lever_pressed_frac"][0]) < 0.1 and not bool(info["success"])
