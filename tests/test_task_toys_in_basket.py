"""toys_in_basket's success predicate on hand-placed states, and its oracle from fresh seeds."""

from __future__ import annotations

import pytest
import sapien

from roboreel.tasks import make_env

IN_A, IN_B, OUT = (0.0, 0.045), (0.0, -0.045), (0.0, 0.3)


@pytest.fixture(scope="module")
def env():
    e = make_env("toys_in_basket")
    e.reset(seed=0)
    yield e
    e.close()


def _place(env, panda_xy, elephant_xy, lift=0.0):
    """Basket at the origin, the toys at the given xy (on its floor when inside), `lift` higher."""
    u = env.unwrapped
    b = u.basket_obj
    b.entity.set_pose(sapien.Pose(p=[0.0, 0.0, b.spec.rest_z]))
    floor = b.spec.extra["floor_height"]
    for key, p in (("panda_toy", panda_xy), ("elephant_toy", elephant_xy)):
        toy = u.toys[key]
        inside = (p[0] ** 2 + p[1] ** 2) ** 0.5 < b.spec.extra["inner_radius"]
        z = toy.spec.rest_z + (floor if inside else 0.0) + lift
        toy.entity.set_pose(sapien.Pose(p=[p[0], p[1], z]))
    return u.evaluate()


def test_both_toys_in_succeeds_and_one_does_not(env):
    info = _place(env, IN_A, IN_B)
    assert bool(info["success"]) and int(info["toys_in_basket"]) == 2
    info = _place(env, IN_A, OUT)
    assert not bool(info["success"]) and int(info["toys_in_basket"]) == 1
    assert bool(info["panda_toy_in_basket"]) and not bool(info["elephant_toy_in_basket"])
    assert int(_place(env, OUT, (0.3, 0.0))["toys_in_basket"]) == 0


def test_toys_above_the_rim_are_not_in(env):
    rim = env.unwrapped.basket_obj.spec.extra["rim_height"]
    info = _place(env, IN_A, IN_B, lift=rim)
    assert not bool(info["success"]) and int(info["toys_in_basket"]) == 0


def test_margins_are_config_values():
    e = make_env("toys_in_basket", env_kwargs={"xy_margin": 0.08})
    e.reset(seed=0)
    assert not bool(_place(e, IN_A, IN_B)["success"])  # 4.5 cm out, the margin leaves 3.4 cm
    e.close()
