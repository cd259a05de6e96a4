"""The cube on the table shared by pick_cube and push_cube (one scene, two goals)."""

from __future__ import annotations

import numpy as np
import sapien
import torch

from roboreel.tasks.base import RoboReelEnv


def _default_cube(scene, name, **kw):
    from roboreel.assets.primitives import build_cube

    return build_cube(scene, name, **kw)


class CubeOnTableEnv(RoboReelEnv):
    """A blue cube lying flat at a random xy (square of half-side `spawn_half_extent`) and yaw."""

    def __init__(self, *args, cube_half_size=0.025, spawn_half_extent=0.1, **kwargs):
        self.cube_half_size = cube_half_size
        self.spawn_half_extent = spawn_half_extent
        super().__init__(*args, **kwargs)

    def _load_task_objects(self, options: dict) -> None:
        built = self.build_object("cube", _default_cube, half_size=self.cube_half_size)
        self.cube, self.cube_spec = built.entity, built.spec

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        rng = self._episode_rng
        p = rng.uniform(-self.spawn_half_extent, self.spawn_half_extent, size=2)
        yaw = rng.uniform(-np.pi, np.pi)
        q = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        self.cube.set_pose(sapien.Pose(p=[p[0], p[1], self.cube_spec.rest_z], q=q))
