"""push_cube's success predicate on hand-placed states, its start after a restore, its oracle."""

from __future__ import annotations

import numpy as np
import sapien

from roboreel.tasks import make_env


def _cube_xy(env):
    return env.unwrapped.cube.pose.p[0, :2].numpy().copy()


def _move_cube(env, xy):
    base = env.unwrapped
    base.cube.set_pose(sapien.Pose(p=[float(xy[0]), float(xy[1]), base.cube_spec.rest_z]))
    return base.evaluate()


def test_cube_pushed_6cm_succeeds_and_4cm_does_not():
    env = make_env("push_cube")
    env.reset(seed=0)
    start = _cube_xy(env)
    assert not bool(env.unwrapped.evaluate()["success"])
    assert not bool(_move_cube(env, start + [0.0, 0.04])["success"])
    info = _move_cube(env, start + [0.06 / np.sqrt(2)] * 2)
    assert bool(info["success"]) and abs(float(info["displacement"]) - 0.06) < 1e-5
    env.close()


def test_threshold_is_a_config_value():
    env = make_env("push_cube", env_kwargs={"push_distance": 0.08})
    env.reset(seed=0)
    assert not bool(_move_cube(env, _cube_xy(env) + [0.06, 0.0])["success"])
    env.close()


def test_a_restored_state_starts_from_the_restored_cube():
    env = make_env("push_cube")
    env.reset(seed=0)
    seeded_start = _cube_xy(env)
    _move_cube(env, seeded_start + [0.1, 0.0])
    state = env.unwrapped.get_state_dict()
    # A bank restore: reconfigure and set the state, skipping _initialize_task.
    env.reset(seed=0, options=dict(reconfigure=True, reset_to_env_states=dict(env_states=state)))
    restored = _cube_xy(env)
    assert np.allclose(restored, seeded_start + [0.1, 0.0], atol=1e-5)
    info = env.unwrapped.evaluate()
    assert float(info["displacement"]) < 1e-5 and not bool(info["success"])
    assert bool(_move_cube(env, restored + [0.0, -0.06])["success"])
    env.close()
