"""pick_cube's success predicate on hand-placed states."""

from __future__ import annotations

import sapien

from roboreel.tasks import make_env


def _lift_to(env, height_of_bottom):
    cube = env.unwrapped.cube
    half = env.unwrapped.cube_spec.half_size[2]
    cube.set_pose(sapien.Pose(p=[0.0, 0.0, half + height_of_bottom]))
    return env.unwrapped.evaluate()


def test_cube_4cm_up_succeeds_and_2cm_does_not():
    env = make_env("pick_cube", env_kwargs={"require_grasp": False})
    env.reset(seed=0)
    assert bool(_lift_to(env, 0.04)["success"])
    assert not bool(_lift_to(env, 0.02)["success"])
    info = _lift_to(env, 0.0)
    assert not bool(info["success"]) and abs(float(info["lift"])) < 1e-6
    env.close()


def test_threshold_is_a_config_value():
    env = make_env("pick_cube", env_kwargs={"lift_height": 0.05, "require_grasp": False})
    env.reset(seed=0)
    assert not bool(_lift_to(env, 0.04)["success"])
    env.close()


def test_a_cube_in_the_air_but_not_held_is_not_lifted():
    env = make_env("pick_cube")
    env.reset(seed=0)
    info = _lift_to(env, 0.04)
    assert not bool(info["grasped"]) and not bool(info["success"])
    env.close()
