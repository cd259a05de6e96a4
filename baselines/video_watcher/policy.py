"""The video watcher as a batched policy: one look at the demo per episode, then scripted motion.

At `reset` each sub-env's demo is watched (`watch.watch`: the cube lifted, slid, or neither);
`act` runs the motion for what was seen (`motion.MOTIONS`) from the newest observation. When
the motion is spent, fails, or nothing was seen, the arm holds its pose until the episode
ends: a failed rollout, not an error. A demo that cannot be read (a missing camera) makes
that sub-env's first chunk the error, recorded as its `policy_error`.
"""

from __future__ import annotations

from collections.abc import Sequence

from baselines.seedo.primitives import Scene, ScriptedRun
from baselines.video_watcher.motion import CUBE, MOTIONS
from baselines.video_watcher.watch import watch
from roboreel.oracles.planner import ObservedPlanner
from roboreel.policies.base import EnvSpec, Episode, Policy


class VideoWatcherPolicy(Policy):
    """Tells pick from push by the cube's motion in the video's pixels, then does it with scripted motion.

    Args:
        demo_cameras: the demo's cameras it watches (the side pair: see `watch`).
    """

    observations = ("proprio", "object_poses")
    uses_demo = True

    def __init__(self, demo_cameras: Sequence[str] = ("left", "right")):
        self.demo_cameras = tuple(demo_cameras)
        self.episodes: dict[int, ScriptedRun] = {}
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
            run = self.episodes[int(i)] = ScriptedRun(scene, self._planner_for(int(i)))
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
        return [self.episodes[int(i)].chunk(obs, b) for b, i in enumerate(env_idx)]

    def episode_info(self, env_idx) -> list[dict]:
        return [dict(self.episodes[int(i)].info) if int(i) in self.episodes else {} for i in env_idx]
