"""empty_basket's success predicate on hand-placed states, its settled start, and its oracle."""

from __future__ import annotations

import numpy as np
import pytest
import sapien
import torch

from roboreel.tasks import make_env


@pytest.fixture(scope="module")
def env():
    e = make_env("empty_basket")
    e.reset(seed=0)
    yield e
    e.close()


def _move(env, key, xy, z=None):
    toy = env.unwrapped.toys[key]
    toy.entity.set_pose(sapien.Pose(p=[xy[0], xy[1], toy.spec.rest_z if z is None else z]))


def _basket_xy(env):
    return env.unwrapped.basket.pose.p[0, :2].tolist()


def test_start_has_both_toys_in_and_they_settle_there(env):
    info = env.unwrapped.evaluate()
    assert not bool(info["success"]) and int(info["toys_out"]) == 0
    qpos = env.unwrapped.agent.robot.get_qpos()[0, :7].numpy()
    for _ in range(10):  # the bank builder's settling
        env.step(np.hstack([qpos, 1.0]).astype(np.float32))
    info = env.unwrapped.evaluate()
    assert int(info["toys_out"]) == 0
    for toy in env.unwrapped.toys.values():
        assert float(toy.entity.linear_velocity[0].norm()) < 0.02


def test_one_toy_out_is_progress_and_two_is_success(env):
    env.reset(seed=1)
    x, y = _basket_xy(env)
    _move(env, "panda_toy", (x, y + 0.25))
    info = env.unwrapped.evaluate()
    assert not bool(info["success"]) and bool(info["panda_toy_out"]) and int(info["toys_out"]) == 1
    _move(env, "elephant_toy", (x, y - 0.25))
    assert bool(env.unwrapped.evaluate()["success"])


def test_a_toy_in_the_air_is_not_out_yet(env):
    """A toy flung above the basket, or flying past its rim, has not been put anywhere."""
    env.reset(seed=2)
    x, y = _basket_xy(env)
    rim = env.unwrapped.basket_obj.spec.extra["rim_height"]
    _move(env, "panda_toy", (x, y + 0.25))
    _move(env, "elephant_toy", (x, y), z=rim + 0.05)
    assert not bool(env.unwrapped.evaluate()["success"])
    _move(env, "elephant_toy", (x, y - 0.25))
    toy = env.unwrapped.toys["elephant_toy"].entity
    toy.set_linear_velocity(torch.tensor([[0.0, -0.5, 0.3]]))
    info = env.unwrapped.evaluate()
    assert bool(info["elephant_toy_out"]) and int(info["toys_resting"]) == 1 and not bool(info["success"])
    toy.set_linear_velocity(torch.zeros(1, 3))
    assert bool(env.unwrapped.evaluate()["success"])


def test_knocking_the_basket_over_or_away_is_not_emptying_it(env):
    env.reset(seed=3)
    x, y = _basket_xy(env)
    _move(env, "panda_toy", (x, y + 0.25))
    _move(env, "elephant_toy", (x, y - 0.25))
    assert bool(env.unwrapped.evaluate()["success"])
    basket = env.unwrapped.basket
    z = float(basket.pose.p[0, 2])
    basket.set_pose(sapien.Pose(p=[x + 0.3, y, z]))  # slid away from under the toys
    info = env.unwrapped.evaluate()
    assert not bool(info["success"]) and not bool(info["basket_in_place"])
    basket.set_pose(sapien.Pose(p=[x, y, z], q=[np.cos(0.5), np.sin(0.5), 0.0, 0.0]))  # tipped ~57 degrees
    assert not bool(env.unwrapped.evaluate()["success"])
    basket.set_pose(sapien.Pose(p=[x, y, z]))
    assert bool(env.unwrapped.evaluate()["success"])
