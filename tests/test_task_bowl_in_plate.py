"""bowl_in_plate's success predicate on hand-placed states, and its oracle."""

from __future__ import annotations

import sapien

from roboreel.tasks import make_env


def _place(env, bowl_xy, bowl_bottom):
    """Plate resting at (0, 0); bowl upright with its bottom at `bowl_bottom` above the table."""
    base = env.unwrapped
    base.plate.set_pose(sapien.Pose(p=[0.0, 0.0, base.plate_spec.rest_z]))
    base.bowl.set_pose(sapien.Pose(p=[bowl_xy[0], bowl_xy[1], bowl_bottom + base.bowl_spec.rest_z]))
    return base.evaluate()


def _floor(env):
    return env.unwrapped.plate_spec.extra["floor_height"]


def test_bowl_on_the_plate_succeeds_and_beside_it_does_not():
    env = make_env("bowl_in_plate")
    env.reset(seed=0)
    assert not bool(env.unwrapped.evaluate()["success"])
    assert bool(_place(env, (0.0, 0.0), _floor(env))["success"])
    assert bool(_place(env, (0.03, -0.02), _floor(env) + 0.004)["success"])
    beside = _place(env, (0.0, 0.2), 0.0)
    assert not bool(beside["success"]) and not bool(beside["bowl_over_plate"])
    env.close()


def test_bowl_over_the_plate_but_not_resting_on_it_fails():
    env = make_env("bowl_in_plate")
    env.reset(seed=0)
    held = _place(env, (0.0, 0.0), 0.05)
    assert bool(held["bowl_over_plate"]) and not bool(held["bowl_on_plate"]) and not bool(held["success"])
    env.close()


def test_plate_area_margin_is_a_config_value():
    env = make_env("bowl_in_plate", env_kwargs={"xy_margin": 0.05})
    env.reset(seed=0)
    assert bool(_place(env, (0.02, 0.0), _floor(env))["success"])
    assert not bool(_place(env, (0.06, 0.0), _floor(env))["success"])
    env.close()
