"""The video watcher as a batched policy: one look at the demo per episode, then scripted motion.

At `reset` each sub-env's demo is watched (`watch.watch`: the cube lifted, slid, or neither);
`act` runs the motion for what was seen (`motion.MOTIONS`) from the newest observation. When
the motion is spent, fails, or nothing was seen, the arm holds its pose until the episode
ends: a failed rollout, not an error. A demo that cannot be read (a missing camera) makes
that sub-env's first chunk the error, recorded as its `policy_error`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from baselines.seedo.primitives import Scene
from baselines.video_watcher.motion import CUBE, MOTIONS
from baselines.video_watcher.watch import watch
from roboreel.oracles.base import OracleFailure
from roboreel.oracles.planner import ObservedPlanner
from roboreel.policies.base import EnvSpec, Episode, Policy


@dataclass
class _Episode:
    """One sub-env's episode: its scene view, planner, what the video showed, and the motion."""

    scene: Scene
    planner: ObservedPlanner
    motion: object = None
    error: BaseException | None = None
    gripper: float = 1.0
    info: dict = field(default_factory=dict)


class VideoWatcherPolicy(Policy):
    """Tells pick from push by the cube's motion in the video's pixels, then does it with scripted motion.

    Args:
        demo_cameras: the demo's cameras it watches (the side pair: see `watch`).
    """

    observations = ("proprio", "object_poses")
    uses_demo = True

    def __init__(self, demo_cameras: Sequence[str] = ("left", "right")):
        self.demo_cameras = tuple(demo_cameras)
        self.episodes: dict[int, _Episode] = {}
        self._planners: dict[int, ObservedPlanner] = {}

    def setup(self, spec: EnvSpec) -> None:
        super().setup(spec)
        if CUBE not in spec.objects:
            raise ValueError(f"the video watcher acts on the cube tasks (pick_cube, push_cube); {spec.task!r} "
                             f"has objects {sorted(spec.objects)}")
        self.objects = dict(spec.objects)

    def _planner_for(self, i: int) -> ObservedPlanner:
        if i not in self._planners:  # built once per sub-env: mplib loads the URDF
            self._planners[i] = ObservedPlanner(self.spec.robot_uids, self.spec.control_freq)
        return self._planners[i]

    def reset(self, episodes: Sequence[Episode], env_idx) -> None:
        for episode, i in zip(episodes, env_idx, strict=True):
            scene = Scene(self.objects)
            run = self.episodes[int(i)] = _Episode(scene, self._planner_for(int(i)))
            if episode.demo is None:
                run.info = {"saw": "no demo"}
                continue
            try:
                sighting = watch(episode.demo, self.demo_cameras)
            except Exception as exc:  # noqa: BLE001  (this rollout's failure: an unreadable demo)
                run.error, run.info = exc, {"watch_error": str(exc)}
                continue
            run.info = sighting.notes()
            if sighting.verdict is not None:
                run.motion = MOTIONS[sighting.verdict](scene, run.planner)  # starts at the first act

    def act(self, obs: dict, env_idx) -> list:
        out = []
        for b, i in enumerate(env_idx):
            run = self.episodes[int(i)]
            if run.error is not None:
                out.append(run.error)
                continue
            run.scene.update({"proprio": obs["proprio"][b],
                              "object_poses": {k: v[b] for k, v in obs["object_poses"].items()}})
            run.planner.observe(run.scene.qpos)
            out.append(self._next(run))
        return out

    def _next(self, run: _Episode) -> np.ndarray:
        """The motion's next chunk, or (spent, failed, none) one step holding the arm where it is."""
        if run.motion is not None:
            try:
                chunk = next(run.motion)
                run.gripper = float(chunk[-1, 7])
                return chunk
            except StopIteration:
                run.motion, run.info["motion_done"] = None, True
            except OracleFailure as exc:
                run.motion, run.info["motion_failure"] = None, str(exc)
        return np.hstack([run.scene.qpos[:7], run.gripper]).astype(np.float32)[None]

    def episode_info(self, env_idx) -> list[dict]:
        return [dict(self.episodes[int(i)].info) if int(i) in self.episodes else {} for i in env_idx]
