"""The shared base of every RoboReel task: table, Panda, cameras, 30 Hz control, distractors.

A task subclasses `RoboReelEnv`, registers itself with `register_task`, and implements
`_load_task_objects` (build its actors), `_initialize_task` (place them), `evaluate`
(the paper's success and partial progress, from simulator state), `strict_conditions`
(what `task.criterion=strict` adds, see `roboreel.tasks.criteria`) and `_task_footprints`
(xy discs of its objects, for the distractor spawner). Everything else is here.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import sapien
import torch
from mani_skill.envs.sapien_env import BaseEnv
from mani_skill.sensors.camera import CameraConfig
from mani_skill.utils import sapien_utils
from mani_skill.utils.registration import register_env
from mani_skill.utils.scene_builder.table import TableSceneBuilder
from mani_skill.utils.structs.types import SimConfig

from roboreel.registry import Registry
from roboreel.tasks import criteria
from roboreel.tasks.cameras import camera_specs, look_at_matrix
from roboreel.tasks.distractors import DistractorMixin
from roboreel.tasks.layout_error import LayoutError
from roboreel.tasks.robot import held_contacts  # importing it registers the roboreel Panda agents

TASKS: Registry[type] = Registry(
    "task", hint="Add one with a file in roboreel/tasks/ and a conf/task/<id>.yaml."
)

ROBOT_BASE = (-0.615, 0.0, 0.0)
REST_QPOS = np.array([0.0, np.pi / 8, 0.0, -np.pi * 5 / 8, 0.0, np.pi * 3 / 4, np.pi / 4, 0.04, 0.04])


def register_task(task_id: str, env_id: str, max_episode_steps: int, version: int):
    """Register a task class with ManiSkill (as `env_id`) and in roboreel's task registry."""

    def deco(cls):
        cls.TASK_ID, cls.ENV_ID, cls.ENV_VERSION = task_id, env_id, version
        cls.MAX_EPISODE_STEPS = max_episode_steps
        register_env(env_id, max_episode_steps=max_episode_steps)(cls)
        TASKS.register(task_id)(cls)
        return cls

    return deco


def _shift_seed(seed, k: int):
    if seed is None or k == 0:
        return seed
    return [s + 1000 * k for s in seed] if isinstance(seed, list | tuple) else seed + 1000 * k


class RoboReelEnv(DistractorMixin, BaseEnv):
    """Base env: ManiSkill table scene, the RoboReel Panda at 30 Hz, calibrated cameras.

    Args:
        robot_uids: `roboreel_panda_lowpoly` (fast CPU rendering) or `roboreel_panda`.
        cameras: names of the cameras to create (front, left, right, overhead,
            egocentric, hand); only these are rendered.
        camera_width, camera_height: sensor resolution in pixels.
        camera_overrides: per-camera field overrides (eye, target, fovy_deg, up).
        distract: add 1-2 kinematic distractors per episode.
        distractor_names: force the distractor identities (for replay).
        robot_init_qpos_noise: std of the Gaussian noise on the rest pose (rad).
        assets: per-object builder overrides ({object: callable(scene, name) -> BuiltAsset}).
        criterion: `paper` or `strict`: which reading `info["success"]` (and so the
            episode's end and its record) follows; both are reported every step.
        arm_rest_speed: strict: no success while an arm joint turns faster (rad/s).
        sensors_on_demand: leave the cameras out of each step's and reset's observation; they are
            rendered when read (`capture_sensors`). Off while ManiSkill builds the env (its
            observation space is read from a full observation).
    """

    SUPPORTED_ROBOTS = ["roboreel_panda", "roboreel_panda_lowpoly"]
    SUPPORTED_OBS_MODES = ("none", "state", "state_dict", "rgb", "rgbd", "depth", "segmentation",
                           "rgb+segmentation", "rgb+depth", "rgb+depth+segmentation")
    TASK_ID = ENV_ID = "base"
    ENV_VERSION = 0
    MAX_EPISODE_STEPS = 0

    def __init__(self, *args, robot_uids="roboreel_panda_lowpoly", cameras=("front",),
                 camera_width=224, camera_height=224, camera_overrides=None, distract=False,
                 distractor_names=None, robot_init_qpos_noise=0.02, assets=None,
                 distractor_clearance=0.25, criterion="paper", arm_rest_speed=criteria.ARM_REST_SPEED,
                 sensors_on_demand=False, **kwargs):
        self.criterion = criteria.check_criterion(criterion)
        self.arm_rest_speed = float(arm_rest_speed)
        self.start_poses: dict | None = None
        self.camera_names = list(cameras)
        self.camera_size = (int(camera_width), int(camera_height))
        self.cameras = camera_specs(camera_overrides)
        self.robot_init_qpos_noise = robot_init_qpos_noise
        self.asset_overrides = dict(assets or {})
        self._init_distractors(distract, distractor_names, distractor_clearance)
        # Distractor identities are drawn when the scene loads, so a distracted env rebuilds
        # its scene every episode; on the GPU each sub-scene's are built once, from the entries
        # (`distractor_scenes`), and a partial reset cannot rebuild.
        kwargs.setdefault("reconfiguration_freq", 1 if distract and kwargs.get("num_envs", 1) == 1 else 0)
        kwargs.setdefault("sim_backend", "physx_cpu")
        self._constructed, self.sensors_on_demand = False, False
        super().__init__(*args, robot_uids=robot_uids, **kwargs)
        self._constructed, self.sensors_on_demand = True, bool(sensors_on_demand)

    def reset(self, seed=None, options=None):
        if self._constructed:
            self.start_poses = None
            obs, info = super().reset(seed=seed, options=options)
            # After the state is set (seeded, or restored by `reset_to_env_states`, which
            # skips `_initialize_task`), so a bank entry starts exactly like its seed.
            self._on_episode_start()
            info.update(self.get_info())
            return obs, info
        # ManiSkill's own reset inside __init__ uses a fixed seed only to build the scene:
        # any valid layout will do, so a seed without one must not make the env unbuildable.
        for attempt in range(100):
            try:
                return super().reset(seed=_shift_seed(seed, attempt), options=options)
            except LayoutError:
                continue
        raise LayoutError(f"{self.TASK_ID}: no valid layout in 100 seeds from {seed}; the spawn regions are too tight")

    # ------------------------------------------------------------------ configuration
    @property
    def _default_sim_config(self):
        # 30 Hz control (the paper) at 150 Hz physics: ManiSkill's own 5 substeps per step.
        return SimConfig(sim_freq=150, control_freq=30)

    @property
    def _default_sensor_configs(self):
        w, h = self.camera_size
        configs = []
        for name in self.camera_names:
            if name not in self.cameras:
                raise KeyError(f"unknown camera {name!r}; known: {sorted(self.cameras)}")
            spec = self.cameras[name]
            fov = float(np.deg2rad(spec.fovy_deg))
            if spec.mount:
                mount = self.agent.robot.links_map[spec.mount]
                configs.append(CameraConfig(f"{name}_camera", sapien.Pose(), w, h, fov, 0.01, 100, mount=mount))
            else:
                pose = sapien.Pose(look_at_matrix(spec))
                configs.append(CameraConfig(f"{name}_camera", pose, w, h, fov, 0.01, 100))
        return configs

    @property
    def _default_human_render_camera_configs(self):
        pose = sapien_utils.look_at(eye=self.cameras["front"].eye, target=self.cameras["front"].target)
        return CameraConfig("render_camera", pose, 512, 512, np.deg2rad(self.cameras["front"].fovy_deg), 0.01, 100)

    # ------------------------------------------------------------------ scene
    def _load_agent(self, options: dict):
        super()._load_agent(options, sapien.Pose(p=list(ROBOT_BASE)))

    def _load_scene(self, options: dict):
        self.table_scene = TableSceneBuilder(self, robot_init_qpos_noise=self.robot_init_qpos_noise)
        self.table_scene.build()
        self.task_objects = {}
        self._load_task_objects(options)
        self._load_distractors(options)

    def build_object(self, key: str, default, **kwargs):
        """Build task object `key` with its default builder, or with the one config gives for it.

        Every task object is kept in `self.task_objects` (key -> BuiltAsset): the distractor
        spawner, the stand-in keypoint tracks and the oracles read it from there.
        """
        builder = self.asset_overrides.get(key, default)
        built = builder(self.scene, name=key, **kwargs) if builder is default else builder(self.scene, name=key)
        self.task_objects[key] = built
        return built

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        with torch.device(self.device):
            self.table_scene.initialize(env_idx)  # poses the table (robot handled below)
            qpos = REST_QPOS + self._episode_rng.normal(0, self.robot_init_qpos_noise, len(REST_QPOS))
            qpos[-2:] = 0.04
            self.agent.reset(qpos[None])
            self.agent.robot.set_pose(sapien.Pose(list(ROBOT_BASE)))
            self._initialize_task(env_idx, options)
            self._place_distractors()

    # ------------------------------------------------------------------ task hooks
    def _load_task_objects(self, options: dict) -> None:
        raise NotImplementedError

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        raise NotImplementedError

    def _task_footprints(self) -> list[tuple[Any, float]]:
        """(xy centre, radius) of every task object after placement."""
        return [(xy(b.entity), b.spec.footprint_radius) for b in self.task_objects.values()]

    def evaluate(self) -> dict:
        raise NotImplementedError

    def strict_conditions(self, info: dict) -> torch.Tensor:
        """What strict adds to the paper's success (batched bool), from `info` and the state."""
        return torch.ones(self.num_envs, dtype=torch.bool, device=self.device)

    # The tasks whose success `judge` can read in this scene (a cube scene judges both cube tasks).
    JUDGED_TASKS: tuple[str, ...] = ()

    def judged_tasks(self) -> tuple[str, ...]:
        """Every task whose success this env can judge on its state: its own, and `JUDGED_TASKS`."""
        return tuple(dict.fromkeys((self.TASK_ID, *self.JUDGED_TASKS)))

    def judge(self, task: str, info: dict) -> torch.Tensor:
        """Task `task`'s success on the current state under this env's criterion (`criterion`: paper or
        strict), batched bool; `info` is this state's (`get_info`). This task's own is its `success`; an
        env sharing its scene with other tasks (`JUDGED_TASKS`) judges theirs from the state too.

        Raises:
            KeyError: a task this scene cannot judge.
        """
        if task == self.TASK_ID:
            return info["success"]
        raise KeyError(f"{self.TASK_ID}'s scene cannot judge {task!r}; it judges {', '.join(self.judged_tasks())}")

    def _on_episode_start(self) -> None:
        """Snapshot what an episode is measured against (each object's start pose)."""
        self.start_poses = {k: getattr(b.entity, "root", b.entity).pose.raw_pose.clone()
                            for k, b in self.task_objects.items()}

    def shift(self, key: str) -> torch.Tensor:
        """How far (xy, m) task object `key` has moved since the episode started, batched."""
        entity = getattr(self.task_objects[key].entity, "root", self.task_objects[key].entity)
        now = entity.pose.p[:, :2]
        start = self.start_poses[key][:, :2] if self.start_poses else now
        return torch.linalg.norm(now - start, dim=1)

    def get_info(self) -> dict:
        with held_contacts(self.agent):  # evaluate() may ask is_grasping of several objects: the contacts read once
            info = super().get_info()
        paper = info["success"].bool()
        arm = criteria.arm_speed(self.agent)
        strict = paper & (arm <= self.arm_rest_speed) & self.strict_conditions(info)
        info.update(success_paper=paper, success_strict=strict, arm_speed=arm)
        info["success"] = strict if self.criterion == "strict" else paper
        return info

    # ------------------------------------------------------------------ ManiSkill plumbing
    def _get_obs_with_sensor_data(self, info: dict, apply_texture_transforms: bool = True) -> dict:
        # A policy answering N-step chunks reads the cameras once per N steps: rendering them at
        # every step (ManiSkill's get_obs) is most of a camera step's cost, so they wait to be read.
        # Nothing here reads the rest of the observation (proprio comes from the agent itself).
        if self.sensors_on_demand:
            return {}
        return super()._get_obs_with_sensor_data(info, apply_texture_transforms)

    def capture_sensors(self) -> dict:
        """Render and read every sensor at the current state: ``{"<cam>_camera": {"rgb": ...}}``,
        what the eager observation of this state holds (`update_render` reads the physics poses)."""
        return self._get_obs_sensor_data()

    def _get_obs_extra(self, info: dict):
        return dict(tcp_pose=self.agent.tcp.pose.raw_pose)

    def compute_dense_reward(self, obs, action, info):
        return info["success"].float()

    def compute_normalized_dense_reward(self, obs, action, info):
        return self.compute_dense_reward(obs, action, info)

    def task_state_hash_payload(self) -> dict:
        """The state whose hash pins the env version (see the version test)."""
        return self.get_state_dict()


def xy(actor) -> np.ndarray:
    """The xy position of a single-env actor as a numpy array."""
    return actor.pose.p[0, :2].cpu().numpy()
