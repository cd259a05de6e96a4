"""Oracle for close_drawer: waypoints along the live prismatic axis of the bottom drawer.

Closed fingers, the hand pitched 45 degrees so their tips lead, come down in front of the
drawer's handle bar; the TCP then moves straight along the drawer's closing direction
(minus the joint's live axis) until the drawer is at its stop, holds, and backs off
(`roboreel.oracles.articulated.push_drawer_closed`).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from roboreel.oracles.articulated import push_drawer_closed
from roboreel.oracles.base import SOLVERS


@SOLVERS.register("close_drawer")
def solve(env, planner) -> Iterator[np.ndarray]:
    """Push the open bottom drawer closed along its live joint axis."""
    yield from push_drawer_closed(env, planner)


solve.revision = 2  # 2: the hand pitched so the fingertips lead; the drawer reaches its stop (strict)
