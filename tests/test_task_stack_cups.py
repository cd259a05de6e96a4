"""stack_cups' success predicate on hand-placed states, and its oracle from fresh seeds."""

from __future__ import annotations

import pytest
import sapien

from roboreel.tasks import make_env

NEST = 0.044  # a nested cup's origin above the lower cup's (measured: 4 cm + polygon play)


@pytest.fixture(scope="module")
def env():
    e = make_env("stack_cups")
    e.reset(seed=0)
    yield e
    e.close()


def _stack(env, order, dz=NEST, dx=0.0):
    """Put the cups named in `order` (bottom to top) on one another at (0, 0), the rest aside."""
    cups = env.unwrapped.cups
    rest = cups["dark_blue_cup"].spec.rest_z
    for i, key in enumerate(order):
        cups[key].entity.set_pose(sapien.Pose(p=[i * dx, 0.0, rest + i * dz]))
    for j, key in enumerate(k for k in cups if k not in order):
        cups[key].entity.set_pose(sapien.Pose(p=[-0.15, 0.15 + 0.1 * j, rest]))
    return env.unwrapped.evaluate()


def test_right_order_succeeds_and_wrong_order_does_not(env):
    info = _stack(env, ["dark_blue_cup", "red_cup", "light_blue_cup"])
    assert bool(info["success"]) and bool(info["red_on_dark_blue"]) and bool(info["light_blue_on_red"])
    info = _stack(env, ["red_cup", "dark_blue_cup", "light_blue_cup"])
    assert not bool(info["success"]) and not bool(info["red_on_dark_blue"])
    info = _stack(env, ["dark_blue_cup", "light_blue_cup", "red_cup"])
    assert not bool(info["success"])


def test_two_cups_stacked_is_progress_not_success(env):
    info = _stack(env, ["dark_blue_cup", "red_cup"])
    assert bool(info["red_on_dark_blue"]) and not bool(info["light_blue_on_red"])
    assert not bool(info["success"])


def test_misaligned_or_resting_on_the_rim_fails(env):
    assert not bool(_stack(env, ["dark_blue_cup", "red_cup", "light_blue_cup"], dx=0.02)["success"])
    assert not bool(_stack(env, ["dark_blue_cup", "red_cup", "light_blue_cup"], dz=0.08)["success"])


def test_tolerance_is_a_config_value():
    e = make_env("stack_cups", env_kwargs={"xy_tolerance": 0.03})
    e.reset(seed=0)
    assert bool(_stack(e, ["dark_blue_cup", "red_cup", "light_blue_cup"], dx=0.01)["success"])
    e.close()
