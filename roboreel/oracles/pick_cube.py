"""Oracle for pick_cube: rank analytic grasps on the cube, pick, lift 10 cm."""

from __future__ import annotations

from roboreel.oracles.base import SOLVERS
from roboreel.oracles.grasps import box_candidates
from roboreel.oracles.templates import choose_grasp, lift, pick


@SOLVERS.register("pick_cube")
def solve(env, planner, lift_by: float = 0.10):
    """Pick the cube with the best-ranked top-down grasp and lift it."""
    pose = env.cube.pose.sp
    grasp = choose_grasp(env, planner, box_candidates(pose.p, pose.q, env.cube_spec.half_size, side=False))
    yield from pick(env, planner, grasp)
    yield from lift(env, planner, lift_by)
