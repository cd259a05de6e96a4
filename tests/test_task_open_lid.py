"""open_lid's success predicate on hand-placed states, and its oracle."""

from __future__ import annotations

import sapien

from roboreel.tasks import make_env


def _place_lid(env, offset_xy, z=None):
    """Lid upright at the pot's xy plus `offset_xy`, its centre at `z` (default: resting on the table)."""
    base = env.unwrapped
    pot = base.pot.pose.p[0].numpy()
    z = base.lid_spec.rest_z if z is None else z
    base.lid.set_pose(sapien.Pose(p=[pot[0] + offset_xy[0], pot[1] + offset_xy[1], z]))
    return base.evaluate()


def test_lid_on_the_pot_fails_and_on_the_table_beside_it_succeeds():
    env = make_env("open_lid")
    env.reset(seed=0)
    seated = env.unwrapped.evaluate()
    assert not bool(seated["success"]) and not bool(seated["lid_off_pot"])
    assert bool(_place_lid(env, (0.0, 0.22))["success"])
    assert bool(_place_lid(env, (-0.15, -0.15))["success"])
    env.close()


def test_lid_beside_the_pot_but_high_or_over_the_pot_fails():
    env = make_env("open_lid")
    env.reset(seed=0)
    high = _place_lid(env, (0.0, 0.22), z=0.2)
    assert bool(high["lid_off_pot"]) and not bool(high["lid_low"]) and not bool(high["success"])
    over = _place_lid(env, (0.05, 0.0), z=0.06)
    assert bool(over["lid_low"]) and not bool(over["lid_off_pot"]) and not bool(over["success"])
    env.close()


def test_pot_area_margin_is_a_config_value():
    env = make_env("open_lid", env_kwargs={"xy_margin": 0.2})
    env.reset(seed=0)
    assert not bool(_place_lid(env, (0.0, 0.22))["success"])
    env.close()
