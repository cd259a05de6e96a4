"""Oracle for empty_basket: two sequential lift-and-place sub-goals, basket to table.

Each toy is grasped top-down inside the basket with the fingers pre-shaped a little wider
than the toy (fully open fingers would strike the basket's wall), lifted until its bottom
clears the rim, carried to the free table spot nearest it on rings around the basket
(clear of the basket, the other toy and any distractor) and set down `release_height`
above the table. The toy nearer the robot goes first.
"""

from __future__ import annotations

import numpy as np

from roboreel.oracles.base import SOLVERS
from roboreel.oracles.planner import GRIPPER_OPEN
from roboreel.oracles.sequential import free_table_spot, put_down
from roboreel.oracles.toys_in_basket import basket_geometry, grasp_toy, toy_xy
from roboreel.tasks.base import ROBOT_BASE

SPOT_GAP = 0.03  # free space kept around the spot's footprint disc


def _obstacles(env, toy) -> list[tuple[np.ndarray, float]]:
    """(xy, radius) discs the toy must not be put on: the basket, the other toy, distractors."""
    b = env.basket_obj
    out = [(toy_xy(b), b.spec.footprint_radius + SPOT_GAP)]
    out += [(toy_xy(t), t.spec.footprint_radius + SPOT_GAP) for t in env.toys.values() if t is not toy]
    out += [(toy_xy(d), d.spec.footprint_radius + SPOT_GAP) for d in env.distractors]
    return out


@SOLVERS.register("empty_basket")
def solve(env, planner, clearance: float = 0.04, below_top: float = 0.025, release_height: float = 0.01):
    """Take out the toy nearer the robot first, then the other; every phase from the live state."""
    base = np.asarray(ROBOT_BASE[:2])
    order = sorted(env.toys.values(), key=lambda t: float(np.linalg.norm(toy_xy(t) - base)))
    for toy in order:
        centre, _, rim_z = basket_geometry(env)
        clear_z = rim_z + clearance + toy.spec.rest_z
        yield from grasp_toy(env, planner, toy, clear_z, below_top)
        ring = env.basket_obj.spec.footprint_radius + toy.spec.footprint_radius + SPOT_GAP
        spot = free_table_spot(toy_xy(toy), centre, [ring + 0.005, ring + 0.055],
                               _obstacles(env, toy), toy.spec.footprint_radius)
        target = [spot[0], spot[1], toy.spec.rest_z + release_height]
        yield from put_down(env, planner, toy.entity, target, pre_height=clear_z - target[2],
                            release=GRIPPER_OPEN)
