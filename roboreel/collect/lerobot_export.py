"""Export a collected folder (`roboreel.collect.record`) to a local LeRobot dataset.

Frame t of an episode is (observation t, action t): ``observation.state`` is the 36-d
proprio before action t, ``observation.images.<cam>`` frame t of the camera's MP4, and
``action`` the 8-d absolute joint target, ``episode_seed`` the episode's reset seed (what
training's leakage guard checks). The observation after the last action has no action, so
it is left out (T frames per trajectory). The task string is the task's ``description``
from ``conf/task/<id>.yaml``. ``meta/roboreel.json`` keeps what the collected meta says of
the recording (robot, cameras, size, rate), which LeRobot's own metadata has no place for
and a policy's visual signature needs. Nothing is pushed to or read from the hub.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import h5py
import numpy as np

from roboreel.collect.lerobot_compat import import_lerobot_dataset, keep_scheduling
from roboreel.collect.record import TRAJECTORY, episode_dirs, read_meta
from roboreel.tasks.proprio import PROPRIO_DIM, PROPRIO_LAYOUT

ACTION_NAMES = [f"joint_{i}" for i in range(7)] + ["gripper"]
ROBOT_TYPE = "panda"
SIDECAR = "meta/roboreel.json"
# What the sidecar keeps of the collected meta (roboreel.training.data.visual_signature reads it).
RECORDING_KEYS = ("task", "condition", "robot_uids", "cameras", "width", "height", "fps")


def conf_dir() -> Path:
    """The repo's Hydra config folder."""
    import roboreel

    return Path(roboreel.__file__).parents[1] / "conf"


def task_description(task: str) -> str:
    """The task's natural-language description, from ``conf/task/<task>.yaml``."""
    from omegaconf import OmegaConf

    path = conf_dir() / "task" / f"{task}.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"no task config {path}")
    return str(OmegaConf.load(path).description)


def state_names() -> list[str]:
    """One name per entry of the 36-d state, from `PROPRIO_LAYOUT` (e.g. ``qpos_3``)."""
    names = [""] * PROPRIO_DIM
    for part, sl in PROPRIO_LAYOUT.items():
        for j, i in enumerate(range(sl.start, sl.stop)):
            names[i] = f"{part}_{j}"
    return names


def lerobot_features(cameras: Sequence[str], width: int, height: int) -> dict:
    """LeRobot feature specs: the state, the action and one video per camera."""
    features = {
        "observation.state": {"dtype": "float32", "shape": (PROPRIO_DIM,), "names": state_names()},
        "action": {"dtype": "float32", "shape": (len(ACTION_NAMES),), "names": ACTION_NAMES},
        "episode_seed": {"dtype": "int64", "shape": (1,), "names": None},
    }
    for cam in cameras:
        features[f"observation.images.{cam}"] = {
            "dtype": "video", "shape": (height, width, 3), "names": ["height", "width", "channels"]}
    return features


def decode_frames(path: Path) -> Iterator[np.ndarray]:
    """The frames of an MP4 as (H, W, 3) uint8 RGB, one at a time."""
    import av

    with av.open(str(path)) as container:
        for frame in container.decode(video=0):
            yield frame.to_ndarray(format="rgb24")


def episode_frames(episode: Path, cameras: Sequence[str]) -> Iterator[dict]:
    """The LeRobot frames of one collected episode, streamed (videos decoded in step)."""
    seed = np.array([read_meta(episode)["seed"]], dtype=np.int64)
    with h5py.File(episode / f"{TRAJECTORY}.h5", "r") as f:
        actions = f["traj_0/actions"][:]
        proprio = f["traj_0/obs/proprio"][:]
    videos = [decode_frames(episode / f"{cam}.mp4") for cam in cameras]
    count = 0
    # The MP4s hold T + 1 frames; zip stops at the first that ends.
    for images in zip(*videos, strict=False):
        if count == len(actions):
            break  # the observation after the last action has no action
        frame = {"observation.state": proprio[count].astype(np.float32),
                 "action": actions[count].astype(np.float32), "episode_seed": seed}
        frame.update({f"observation.images.{cam}": img for cam, img in zip(cameras, images, strict=True)})
        yield frame
        count += 1
    if count < len(actions):
        raise ValueError(f"{episode}: the videos hold {count} frames for {len(actions)} actions")


def export_lerobot(collected: str | Path, root: str | Path, repo_id: str | None = None,
                   max_episodes: int | None = None, log: Callable[[str], None] | None = print) -> Path:
    """Write the episodes of a collected folder into a new local LeRobot dataset.

    Args:
        collected: a folder written by `roboreel.collect.collect`.
        root: the LeRobot dataset folder to create (must not exist yet).
        repo_id: the dataset's id; defaults to ``roboreel/<task>-<ND|WD>``.
        max_episodes: export only the first N episodes, in collection order (None: all of them).
        log: where the one line per episode goes (None: silent).

    Returns:
        The dataset root.

    Raises:
        ImportError: the optional lerobot extra is not installed.
        FileExistsError: `root` exists (LeRobot creates it; an export is not appended to).
    """
    collected, root = Path(collected).expanduser(), Path(root).expanduser()
    episodes = episode_dirs(collected)[:max_episodes]
    if not episodes:
        raise FileNotFoundError(f"no collected episodes in {collected}")
    if root.exists():
        raise FileExistsError(f"{root} exists: export into a new folder")
    meta = read_meta(episodes[0])
    repo_id = repo_id or f"roboreel/{meta['task']}-{meta['condition']}"
    description = task_description(meta["task"])
    # A local export: never ask the hub (LeRobot would look a missing revision up there).
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    dataset_cls = import_lerobot_dataset()
    dataset = dataset_cls.create(
        repo_id, fps=meta["fps"], root=root, robot_type=ROBOT_TYPE, use_videos=True,
        features=lerobot_features(meta["cameras"], meta["width"], meta["height"]))
    log = log or (lambda _msg: None)
    for episode in episodes:
        start = time.perf_counter()
        for frame in episode_frames(episode, meta["cameras"]):
            dataset.add_frame(frame, task=description)
        with keep_scheduling():  # SVT-AV1 would leave this process at real-time priority
            dataset.save_episode()
        log(f"export {repo_id} {episode.name}: {time.perf_counter() - start:.1f} s")
    recording = {k: meta[k] for k in RECORDING_KEYS if k in meta}
    (root / SIDECAR).write_text(json.dumps(dict(recording, repo_id=repo_id, source=str(collected)), indent=1))
    return root
