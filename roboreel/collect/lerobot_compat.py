"""Importing LeRobot (an optional extra) on this project's CPU torch.

LeRobot 0.3.2 is installed without its declared requirements (it caps gymnasium below 1,
which ManiSkill's gymnasium 1.4 cannot meet): ``pip install -e ".[lerobot]"`` brings the
rest, then ``pip install --no-deps lerobot==0.3.2``. Its dataset module imports
torchvision, which needs `prepare_torchvision` first here (`roboreel.torchvision_hook` says why).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

from roboreel.torchvision_hook import prepare_torchvision

LEROBOT_INSTALL = 'pip install -e ".[lerobot]" && pip install --no-deps lerobot==0.3.2'


def _from_lerobot(module: str, names: tuple[str, ...], needed_for: str):
    """`names` from LeRobot's `module`, imported on demand (ImportError naming the install if absent)."""
    import importlib

    prepare_torchvision()
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(f"{needed_for} needs the optional lerobot extra: {LEROBOT_INSTALL} "
                          f"({type(exc).__name__}: {exc})") from exc
    return tuple(getattr(mod, n) for n in names)


def import_lerobot_dataset():
    """LeRobot's `LeRobotDataset` class, imported on demand.

    Raises:
        ImportError: LeRobot (the optional ``lerobot`` extra) is not installed.
    """
    return _from_lerobot("lerobot.datasets.lerobot_dataset", ("LeRobotDataset",), "LeRobot export")[0]


def import_diffusion_policy():
    """LeRobot's `DiffusionPolicy` and `DiffusionConfig` (UniSkill's downstream policy), on demand.

    Raises:
        ImportError: LeRobot (the optional ``lerobot`` extra) is not installed.
    """
    policy = _from_lerobot("lerobot.policies.diffusion.modeling_diffusion", ("DiffusionPolicy",), "UniSkill")[0]
    config = _from_lerobot("lerobot.policies.diffusion.configuration_diffusion", ("DiffusionConfig",), "UniSkill")[0]
    return policy, config


def video_backend() -> str:
    """LeRobot's decoder to use: torchcodec when it loads, else pyav.

    LeRobot 0.3's "pyav" backend reads through ``torchvision.io.VideoReader``, which
    torchvision 0.28 no longer has: with the extra's pins torchcodec is the one that works.
    """
    try:
        from torchcodec.decoders import VideoDecoder  # noqa: F401
    except (ImportError, OSError, RuntimeError):
        return "pyav"
    return "torchcodec"


@contextmanager
def keep_scheduling() -> Iterator[None]:
    """Give the calling thread back its scheduling policy after LeRobot has encoded videos.

    LeRobot's default codec, SVT-AV1 (libsvtav1), switches the thread that opens the encoder
    to SCHED_FIFO at priority 99 wherever it is allowed to (as root). Every process forked or
    spawned later inherits it: measured here, the test process running after an export
    started two rollout workers at FIFO 99, which took both cores, and a camera env built in
    another process did not finish in 200 s. (`tests/test_collect.py` checks it is undone.)
    """
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        yield
    finally:
        if os.sched_getscheduler(0) != policy or os.sched_getparam(0) != param:
            os.sched_setscheduler(0, policy, param)
