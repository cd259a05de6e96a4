"""Building a RoboReel env from config (the `_target_` of `conf/env`)."""

from __future__ import annotations

import functools
import os
from collections.abc import Sequence

import gymnasium as gym

from roboreel.tasks.base import TASKS
from roboreel.tasks.cameras import DEFAULT_CAMERA_SIZE
from roboreel.tasks.robot import ROBOT_UIDS

os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")


@functools.cache
def hold_renderer(sim_backend: str):
    """Make SAPIEN's renderer on ManiSkill's render device, and keep it for the process.

    SAPIEN keeps one renderer a process, made on the device of whatever first needs it, and
    refuses a render system on any other. An unrendered env still makes render materials (URDF
    visuals, asset colours); made first, they would pick SAPIEN's default device (here
    "pci:0000:00:00.0", not the "cpu" ManiSkill asks for) and every rendered env made later in
    the process would fail. Made here first, on the device ManiSkill renders on, it is shared.
    """
    import sapien
    from mani_skill.envs.utils.system.backend import parse_sim_and_render_backend

    device = parse_sim_and_render_backend(sim_backend, "gpu").render_device
    try:
        return sapien.render.RenderSystem(device) if device is not None else None
    except RuntimeError:  # no renderer on this machine: unrendered envs still work, rendered ones say why
        return None


def resolve_robot_visuals(robot_visuals: str) -> str:
    """`auto` means low-poly visuals without a CUDA device (CPU rendering), full ones with."""
    if robot_visuals == "auto":
        import torch

        return "original" if torch.cuda.is_available() else "lowpoly"
    if robot_visuals not in ROBOT_UIDS:
        raise ValueError(f"robot_visuals must be auto, {' or '.join(ROBOT_UIDS)}; got {robot_visuals!r}")
    return robot_visuals


def make_env(task: str, *, cameras: Sequence[str] = (), camera_width: int | None = None,
             camera_height: int | None = None, distract: bool = False, robot_visuals: str = "auto",
             max_episode_steps: int | None = None, env_kwargs: dict | None = None,
             assets: dict | None = None, obs_mode: str | None = None, num_envs: int = 1,
             sim_backend: str = "physx_cpu", criterion: str = "paper", render: bool | None = None,
             sensors_on_demand: bool = False) -> gym.Env:
    """Create the ManiSkill env of a RoboReel task.

    Args:
        task: task id (see `roboreel.tasks.TASKS`).
        cameras: cameras to render; none means no rendering at all (obs_mode "none").
        camera_width, camera_height: sensor resolution (None: `DEFAULT_CAMERA_SIZE`; a run
            settles the config's null first, from the policy's checkpoint).
        distract: add distractors (and so use the distracted bank).
        robot_visuals: "auto", "lowpoly" or "original".
        max_episode_steps: horizon; defaults to the task's registered value.
        env_kwargs: task parameters (tolerances, sizes) passed to the env class.
        assets: per-object builder overrides (callables taking scene and name).
        obs_mode: ManiSkill observation mode; defaults to "rgb" with cameras, else "none".
        num_envs: parallel sub-envs (more than one only on the GPU simulation).
        sim_backend: "physx_cpu" or "physx_cuda" (the gpu executor).
        criterion: "paper" or "strict" (`roboreel.tasks.criteria`): what `info["success"]` reads.
        render: build SAPIEN's render system (None: only with cameras). Without it a rebuild
            skips every visual (the floor's mesh, the robot's render bodies), which halves an
            exact restore, with the same physics to the bit (tested). A policy reading no
            camera is filmed (`env.render()`) only with `render=True`.
        sensors_on_demand: the cameras are rendered when read (`RoboReelEnv.capture_sensors`), not
            at every step and reset: what the rollout loop's envs do (`eval.camera_render`).
    """
    cls = TASKS.get(task)
    default_width, default_height = DEFAULT_CAMERA_SIZE
    kwargs = dict(env_kwargs or {})
    if assets:
        kwargs["assets"] = assets
    if not (bool(cameras) if render is None else render):
        hold_renderer(sim_backend)
        kwargs["render_backend"] = "none"  # else ManiSkill's default: CUDA where there is one
    return gym.make(
        cls.ENV_ID,
        obs_mode=obs_mode or ("rgb" if cameras else "none"),
        control_mode="pd_joint_pos",
        robot_uids=ROBOT_UIDS[resolve_robot_visuals(robot_visuals)],
        cameras=tuple(cameras),
        camera_width=default_width if camera_width is None else camera_width,
        camera_height=default_height if camera_height is None else camera_height,
        distract=distract,
        max_episode_steps=max_episode_steps or cls.MAX_EPISODE_STEPS,
        render_mode=None,
        num_envs=num_envs,
        sim_backend=sim_backend,
        criterion=criterion,
        sensors_on_demand=sensors_on_demand,
        **kwargs,
    )
