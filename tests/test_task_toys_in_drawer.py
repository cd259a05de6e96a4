"""toys_in_drawer's success predicate on hand-placed toy and drawer states, and its oracle."""

from __future__ import annotations

import pytest
import sapien

from roboreel.tasks import make_env


def _place(env, closed_frac, toy_in_drawer=True, lift=0.0):
    """Push the drawer in by `closed_frac` of its opening, then put the toy in it (or leave it)."""
    base = env.unwrapped
    qpos = base.cabinet.get_qpos().clone()
    qpos[0, base._drawer_q_index] = (1.0 - closed_frac) * float(base.initial_opening[0])
    base.cabinet.set_qpos(qpos)
    extra = base.cabinet_spec.extra
    if toy_in_drawer:
        centre = extra["drawer_inner_boxes"][base.drawer_link.name]["center"]
        spot = (base.drawer_link.pose.sp * sapien.Pose(p=list(centre))).p
        floor = (base.cabinet.pose.sp * sapien.Pose(p=[0, 0, extra["lowest_drawer_z"][0]])).p[2]
        base.toy.set_pose(sapien.Pose(p=[spot[0], spot[1], floor + base.toy_spec.rest_z + lift]))
    return base.evaluate()


@pytest.fixture
def env():
    env = make_env("toys_in_drawer")
    env.reset(seed=0)
    yield env
    env.close()


def test_toy_in_drawer_closed_60_percent_succeeds_and_40_percent_does_not(env):
    info = _place(env, 0.6)
    assert bool(info["toy_in_drawer"]) and bool(info["success"])
    info = _place(env, 0.4)
    assert bool(info["toy_in_drawer"]) and not bool(info["success"])


def test_closed_drawer_without_the_toy_is_not_success(env):
    info = _place(env, 0.9, toy_in_drawer=False)  # the toy stays on the table
    assert not bool(info["toy_in_drawer"]) and not bool(info["success"])


def test_toy_above_the_second_drawer_floor_is_not_in_the_drawer(env):
    info = _place(env, 0.0, lift=0.15)
    assert not bool(info["toy_in_drawer"]) and not bool(info["success"])


def test_close_fraction_is_a_config_value():
    env = make_env("toys_in_drawer", env_kwargs={"close_fraction": 0.7})
    env.reset(seed=0)
    assert not bool(_place(env, 0.6)["success"])
    env.close()
