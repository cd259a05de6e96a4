"""The scripted motion for each thing the video watcher can see, from the policy's observations.

Nothing here is new motion code: a lift is SeeDo's `pick` primitive (top-down grasp, lift
8 cm, checked), a slide is the push_cube oracle's `push` (closed gripper lowered beside a
face, straight push of 8 cm), both planned by an `ObservedPlanner` from the last proprio and
the cube's observed pose, so they run on every executor without the env.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np

from baselines.seedo.primitives import Scene, pick
from baselines.video_watcher.watch import LIFTED, SLID
from roboreel.oracles.push_cube import push

CUBE = "cube"  # the task object's key in pick_cube and push_cube (`task_objects`, `object_poses`)


def lift(scene: Scene, planner) -> Iterator[np.ndarray]:
    """Grasp the cube from above and lift it clear of the table."""
    yield from pick(scene, planner, CUBE)


def slide(scene: Scene, planner) -> Iterator[np.ndarray]:
    """Push the cube along the table (read when the generator starts: the live pose)."""
    yield from push(planner, scene.poses[CUBE], float(scene.specs[CUBE].half_size[0]))


MOTIONS: dict[str, Callable[[Scene, object], Iterator[np.ndarray]]] = {LIFTED: lift, SLID: slide}
