"""Oracle for toys_in_basket: two sequential pick-and-places, each toy lowered into the basket.

Each toy is grasped top-down (the TCP `below_top` under its top, the fingers pre-shaped a
little wider than the toy), lifted until its bottom clears the basket's rim, carried above
its slot and lowered straight down until its bottom is `release_height` above the basket's
floor, then released with the fingers opened only slightly, clear of the wall. The slots
lie `slot_offset` on either side of the basket's centre: the first along the line from the
second toy to the first, the second opposite where the first actually came to rest.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from roboreel.oracles.base import SOLVERS
from roboreel.oracles.sequential import box_top_candidates, gripper_for_width, pick_up, put_down

FINGER_CLEARANCE = 0.02  # extra opening beyond the grasp width, for pre-shaping and release


def basket_geometry(env) -> tuple[np.ndarray, float, float]:
    """The basket's live centre xy, its floor height and its rim height (world z)."""
    b = env.basket_obj
    p = b.entity.pose.p[0].cpu().numpy()
    bottom = float(p[2]) - b.spec.rest_z
    return p[:2], bottom + b.spec.extra["floor_height"], bottom + b.spec.extra["rim_height"]


def unit(v: np.ndarray, fallback=(0.0, 1.0)) -> np.ndarray:
    """`v` normalized, or `fallback` when `v` is (nearly) zero."""
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-6 else np.asarray(fallback, float)


def grasp_toy(env, planner, toy, clear_z: float, below_top: float) -> Iterator[np.ndarray]:
    """Grasp `toy` (BuiltAsset) top-down and lift its origin to `clear_z`; returns the Grasp."""
    candidates = box_top_candidates(toy.entity, toy.spec.half_size, below_top)
    width = min((c.width for c in candidates), default=0.0)
    # keep the candidates the pre-shaped opening fits (the toy's narrower side)
    candidates = [c for c in candidates if c.width <= width + FINGER_CLEARANCE / 2]
    opening = gripper_for_width(width + FINGER_CLEARANCE)
    return (yield from pick_up(env, planner, toy.entity, candidates, clear_z=clear_z, opening=opening))


def toy_xy(toy) -> np.ndarray:
    return toy.entity.pose.p[0, :2].cpu().numpy()


@SOLVERS.register("toys_in_basket")
def solve(env, planner, slot_offset: float = 0.045, release_height: float = 0.015,
          clearance: float = 0.04, below_top: float = 0.025):
    """Put the toy nearer the basket in first, then the other; every phase from the live state."""
    centre, _, _ = basket_geometry(env)
    order = sorted(env.toys.values(), key=lambda t: float(np.linalg.norm(toy_xy(t) - centre)))
    side = unit(toy_xy(order[0]) - toy_xy(order[1]))
    for i, toy in enumerate(order):
        centre, floor_z, rim_z = basket_geometry(env)
        if i == 1:  # opposite the first toy, where it really lies now
            side = -unit(toy_xy(order[0]) - centre, fallback=-side)
        clear_z = rim_z + clearance + toy.spec.rest_z
        grasp = yield from grasp_toy(env, planner, toy, clear_z, below_top)
        slot = centre + slot_offset * side
        target = [slot[0], slot[1], floor_z + release_height + toy.spec.rest_z]
        release = gripper_for_width(grasp.width + FINGER_CLEARANCE)
        yield from put_down(env, planner, toy.entity, target, pre_height=clear_z - target[2], release=release)
