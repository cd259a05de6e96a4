"""Oracle for press_toaster: come down onto the lever, press along its live slider axis, hold.

The closed fingers, pointing down and closing along the lever's face, stop just above
the knob; the TCP then moves along the slider's live axis (the joint frame's x, positive
down) past the bottom of its travel, and holds that target so the controller keeps
pressing against the return spring until success is registered.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import sapien
from transforms3d.quaternions import quat2mat

from roboreel.oracles.articulated import descend_onto, joint_axis, slide_along, top_down_q
from roboreel.oracles.base import SOLVERS
from roboreel.oracles.planner import GRIPPER_CLOSED


@SOLVERS.register("press_toaster")
def solve(env, planner, out_from_face: float = 0.008, above: float = 0.01,
          overshoot: float = 0.015, clearance: float = 0.04, hold: int = 45) -> Iterator[np.ndarray]:
    """Press the toaster's lever to the bottom and hold it there.

    Args:
        env: the press_toaster env.
        planner: the `PandaPlanner`.
        out_from_face: how far the fingers sit outward of the knob's centre, away from the
            toaster's face, so the hand stays clear of the toaster's top edge.
        above: gap between the fingertips and the knob's top before the press.
        overshoot: how far past the bottom of the travel the TCP is commanded (the press
            force is the controller's error times its stiffness).
        clearance: height above the knob from which the fingers come down.
        hold: steps to hold the pressed target (the spring pushes back).
    """
    extra = env.toaster_spec.extra
    down = joint_axis(env.lever_joint)
    face_out = quat2mat(env.toaster.pose.sp.q)[:, 0] * -1.0  # the lever's face looks along local -x
    knob = env.lever_link.pose.sp.p
    top = knob - down * extra["knob_half_size"][2]
    q = top_down_q(face_out, near=env.agent.tcp.pose.sp.q)
    start = sapien.Pose(p=top - down * above + face_out * out_from_face, q=q)
    yield from descend_onto(env, planner, start, GRIPPER_CLOSED, clearance, "above the lever")
    lo, hi = (float(v) for v in env.lever_joint.limits[0])
    travel = above + (hi - lo) + overshoot
    yield slide_along(env, planner, down, travel, GRIPPER_CLOSED, "press along the slider", hold=hold)
