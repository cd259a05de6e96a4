"""Oracle for bowl_in_plate: grasp the bowl's rim, carry it over the plate, set it down.

The bowl (15 cm across) is wider than the Panda opens (8 cm), so the analytic candidates
are rim grasps: top-down, the fingers straddling the wall at points around the rim, the
closing axis radial. They are ranked by the paper's cost (`rank_grasps`) and executed
with the five-phase template; the place target keeps the grasp's offset from the bowl's
centre, measured from the live poses after the lift, so the bowl lands centred, and
only grasps that can also reach that place pose, with the outer finger clear of the
plate and the distractors, are ranked.
"""

from __future__ import annotations

import numpy as np
import sapien

from roboreel.oracles.base import SOLVERS
from roboreel.oracles.grasps import DOWN, Grasp, grasp_pose
from roboreel.oracles.templates import choose_grasp, lift, pick, place


def rim_candidates(center, bottom_z: float, radius: float, wall: float, rim_height: float,
                   depth: float, n: int = 16, phase: float = 0.0) -> list[Grasp]:
    """Top-down grasps across a round container's wall at `n` points around its rim.

    Args:
        center: the container's xy centre (world).
        bottom_z: world z of its bottom.
        radius: outer radius at the rim.
        wall: wall thickness at the rim.
        rim_height: rim height above the bottom.
        depth: how far below the rim the TCP goes.
        n: number of rim points.
        phase: angle of the first rim point (rad).
    """
    out = []
    r = radius - wall / 2
    for th in phase + np.linspace(0.0, 2 * np.pi, n, endpoint=False):
        radial = np.array([np.cos(th), np.sin(th), 0.0])
        p = np.array([center[0], center[1], bottom_z + rim_height - depth]) + r * radial
        out.append(Grasp(grasp_pose(DOWN, radial, p), DOWN, radial, wall))
    return out


def _plate_floor(env) -> float:
    """World z of the plate's floor (where the bowl's foot lands)."""
    plate_z = env.plate.pose.sp.p[2] - env.plate_spec.rest_z
    return float(plate_z + env.plate_spec.extra.get("floor_height", 0.0))


def placeable(env, planner, grasps: list[Grasp], bottom_z: float, drop_height: float) -> list[Grasp]:
    """The rim grasps that can also set the bowl down on the plate's centre (IK at the place).

    A grasp on the far side of the bowl may be reachable where the bowl is but not where it
    goes; checking both ends keeps the ranking from picking one that fails halfway.
    """
    bowl, plate = env.bowl.pose.sp.p, env.plate.pose.sp.p
    lower = _plate_floor(env) + drop_height - bottom_z
    shift = np.r_[plate[:2] - bowl[:2], lower]
    return [g for g in grasps if planner.ik(sapien.Pose(p=g.pose.p + shift, q=g.pose.q)) is not None]


def clear_of_neighbours(env, grasps: list[Grasp], reach: float = 0.06, margin: float = 0.01) -> list[Grasp]:
    """The rim grasps whose outer finger comes down clear of the plate and every distractor.

    The open outer finger reaches `reach` beyond the TCP along the (radial) closing axis.
    Where the plate lies within a finger's width of the bowl, the cheapest rim grasp is often
    the one facing it, and that finger then lands on the plate's rim and drags the plate
    along during the lift (ND entries 182 and 184 moved it 5.1 and 7.5 cm: strict fails).
    """
    others = [(env.plate.pose.sp.p[:2], env.plate_spec.footprint_radius)]
    others += [(d.entity.pose.sp.p[:2], d.spec.footprint_radius) for d in getattr(env, "distractors", [])]
    return [g for g in grasps
            if all(np.linalg.norm(g.pose.p[:2] + reach * g.closing[:2] - q) >= r + margin for q, r in others)]


@SOLVERS.register("bowl_in_plate")
def solve(env, planner, depth: float = 0.03, lift_by: float = 0.12, drop_height: float = 0.01):
    """Pick the bowl by its rim, lift it, lower it onto the plate's centre, release.

    Args:
        env: the unwrapped bowl_in_plate env.
        planner: its `PandaPlanner`.
        depth: TCP depth below the rim when grasping (m). The Panda's pads are under 2 cm
            tall and the wall flares; measured over 90 fresh seeds, 3 cm below the rim
            held the bowl in 89 (2 cm: 23 of 30, 2.5 cm: 86 of 90), shallower grasps let
            it tilt out of the fingers during the lift.
        lift_by: lift height after the grasp (m).
        drop_height: gap between the bowl's bottom and the plate's floor at release (m).
    """
    bowl = env.bowl.pose.sp
    extra = env.bowl_spec.extra
    bottom = bowl.p[2] - env.bowl_spec.rest_z
    wall = extra["radius"] - extra["inner_radius"]
    # Half a wall segment off the collision pieces' seams: the fingers close on a flat piece.
    rim = rim_candidates(bowl.p, bottom, extra["radius"], wall, extra["rim_height"], depth, phase=np.pi / 16)
    ok = placeable(env, planner, rim, bottom, drop_height)
    grasp = choose_grasp(env, planner, clear_of_neighbours(env, ok) or ok or rim)
    yield from pick(env, planner, grasp)
    yield from lift(env, planner, lift_by)
    # From the live poses: the bowl may have shifted in the hand during the lift.
    tcp, bowl = env.agent.tcp.pose.sp, env.bowl.pose.sp
    tcp_above_bottom = tcp.p[2] - (bowl.p[2] - env.bowl_spec.rest_z)
    plate = env.plate.pose.sp
    target = np.r_[plate.p[:2] + (tcp.p[:2] - bowl.p[:2]), _plate_floor(env) + drop_height + tcp_above_bottom]
    yield from place(env, planner, target)


solve.revision = 2  # 2: rim grasps whose outer finger would land on the plate (or a distractor) are not chosen
