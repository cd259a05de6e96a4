"""Oracle for stack_cups: two sequential five-phase pick-and-places that nest the cups.

Red goes into dark blue, then light blue into red. Each cup is grasped top-down near its
rim (the palm clears the rim, the fingertips clear the lower cup's rim once nested), lifted
until its base clears the tallest cup on the table, carried above the lower cup and
lowered straight down until it is `drop` above its nested height, then released: the
tapered walls centre it as it slides the last millimetres in.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from roboreel.oracles.base import SOLVERS, OracleFailure
from roboreel.oracles.sequential import (
    FINGERTIP_BELOW_TCP,
    HAND_ABOVE_TCP,
    pick_up,
    put_down,
    retreat_to,
    ring_candidates,
)

ORDER = (("red_cup", "dark_blue_cup"), ("light_blue_cup", "red_cup"))  # (upper, lower)


def _cup_base_z(built) -> float:
    return float(built.entity.pose.p[0, 2]) - built.spec.rest_z


def _tallest_top(env) -> float:
    return max(float(b.entity.pose.p[0, 2]) + b.spec.half_size[2] for b in env.cups.values())


def nest(env, planner, upper, lower, grasp_height: float, drop: float,
         clearance: float, settle_steps: int) -> Iterator[np.ndarray]:
    """Pick cup `upper` and nest it in cup `lower` (both BuiltAssets)."""
    ex = upper.spec.extra
    # The palm must clear the rim, and once nested the fingertips the lower cup's rim.
    grasp_height = min(max(grasp_height, ex["rim_height"] - HAND_ABOVE_TCP + 0.01),
                       ex["rim_height"] - 0.005)
    if grasp_height - FINGERTIP_BELOW_TCP + ex["nest_height"] <= lower.spec.extra["rim_height"]:
        raise OracleFailure(f"{upper.spec.name}: nested, the fingertips would strike the lower rim")
    radius = ex["bottom_radius"] + (ex["top_radius"] - ex["bottom_radius"]) * grasp_height / ex["rim_height"]
    p = upper.entity.pose.p[0].cpu().numpy()
    candidates = ring_candidates(p[:2], _cup_base_z(upper) + grasp_height, 2 * radius)
    carry_z = _tallest_top(env) + clearance + upper.spec.half_size[2]
    yield from pick_up(env, planner, upper.entity, candidates, clear_z=carry_z)
    target = lower.entity.pose.p[0].cpu().numpy() + [0.0, 0.0, ex["nest_height"] + drop]
    yield from put_down(env, planner, upper.entity, target, pre_height=max(0.04, carry_z - target[2]),
                        settle_steps=settle_steps)


@SOLVERS.register("stack_cups")
def solve(env, planner, grasp_height: float = 0.06, drop: float = 0.01, clearance: float = 0.04,
          settle_steps: int = 10):
    """Nest red in dark blue, then light blue in red; every phase from the live state.

    Args:
        settle_steps: steps held above the lower cup before the descent is re-aimed (a cup
            that had slid 7 mm in the hand during the transport was lowered that far off the
            lower one's axis, caught its rim, tilted the stack, and the stack toppled on
            release: ND entry 194 under strict).
    """
    for upper, lower in ORDER:
        yield from nest(env, planner, env.cups[upper], env.cups[lower], grasp_height, drop, clearance, settle_steps)
    yield from retreat_to(env, planner, _tallest_top(env) + 0.1)


solve.revision = 2  # 2: the arm settles above the lower cup and the descent is re-aimed
