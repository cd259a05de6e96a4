"""Robot episodes read back from a LeRobot export (``train.robot_data=lerobot``).

`roboreel.collect export` writes a collected folder into a LeRobot dataset at
``${data.root}/lerobot/<task>/<condition>``; this reads it through LeRobot's own
`LeRobotDataset`, with `delta_timestamps` spanning the longest episode, so one item at an
episode's first frame holds that whole episode's frames (LeRobot marks the steps past its end ``*_is_pad``);
state, action and seed come from its table. Frames are decoded once at the learner's size and
cached as ``.npy`` under the dataset's ``.roboreel-cache/``, as the collected path caches.

A LeRobot episode has T (observation, action) frames: the observation after the last
action is not exported. `RobotEpisode` holds T actions and T + 1 observations, so the
last action is dropped here (the hold at the end of a trajectory), never invented.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from roboreel.seeds import BANK_SEED_START, in_range
from roboreel.training.episodes import (
    LeakageError,
    RobotEpisode,
    TrainingDataError,
    cached_array,
    resize_images,
)

STATE, ACTION, SEED = "observation.state", "action", "episode_seed"


def lerobot_dir(data_root: str | Path, task: str, condition: str) -> Path:
    return Path(data_root).expanduser() / "lerobot" / task / condition


def export_command(data_root: str | Path, task: str, condition: str) -> str:
    collected = Path(data_root).expanduser() / "robot" / task / condition
    return f"python -m roboreel.collect export {collected} {lerobot_dir(data_root, task, condition)}"


def read_recording(folder: Path, task: str, condition: str, data_root) -> dict:
    """The export's ``meta/roboreel.json`` (robot, cameras, size, rate, repo id)."""
    from roboreel.collect.lerobot_export import SIDECAR

    path = folder / SIDECAR
    if not path.is_file():
        what = "no LeRobot dataset" if not (folder / "meta" / "info.json").is_file() else \
            f"a LeRobot dataset without {SIDECAR} (not written by roboreel.collect export)"
        raise TrainingDataError(f"{folder} holds {what}; export the collected trajectories: "
                                f"{export_command(data_root, task, condition)}")
    return json.loads(path.read_text())


def open_dataset(folder: Path, repo_id: str, cameras):
    """The dataset with `delta_timestamps` over its longest episode for the cameras."""
    import os

    from roboreel.collect.lerobot_compat import import_lerobot_dataset, video_backend

    os.environ.setdefault("HF_HUB_OFFLINE", "1")  # a local dataset: never ask the hub
    dataset_cls = import_lerobot_dataset()
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    meta = LeRobotDatasetMetadata(repo_id, root=folder)
    longest = max(int(e["length"]) for e in meta.episodes.values())
    deltas = [i / meta.fps for i in range(longest)]
    return dataset_cls(repo_id, root=folder, delta_timestamps={f"observation.images.{c}": deltas for c in cameras},
                       video_backend=video_backend())


def read_episode(dataset, index: int, cameras, size: tuple[int, int], cache: Path) -> RobotEpisode:
    """Episode `index` of `dataset` as a `RobotEpisode`: state, action and seed from its table,
    frames from one `delta_timestamps` item, decoded only when their cache at `size` is missing."""
    import torch

    start = int(dataset.episode_data_index["from"][index])
    length = int(dataset.episode_data_index["to"][index]) - start
    rows = dataset.hf_dataset.select(range(start, start + length))
    seed = int(torch.stack(list(rows[SEED])).reshape(-1)[0])
    if in_range(seed, BANK_SEED_START):
        raise LeakageError(f"{dataset.root} episode {index}: seed {seed} is an evaluation bank seed; "
                           "training data must come from roboreel.collect's own seed range")
    h, w = size
    item = {}  # decoded on the first camera whose cache is missing: every camera at once

    def decode(cam):
        if not item:
            item.update(dataset[start])
            if bool(item[f"observation.images.{cam}_is_pad"][:length].any()):
                raise TrainingDataError(f"{dataset.root} episode {index}: LeRobot padded frames inside the episode")
        video = item[f"observation.images.{cam}"][:length]  # (T, 3, H, W) in [0, 1]
        return resize_images((video.permute(0, 2, 3, 1).clamp(0, 1) * 255).round().byte().numpy(), size)

    frames = {cam: cached_array(cache / f"episode_{index:06d}-{cam}-{h}x{w}.npy", lambda c=cam: decode(c))
              for cam in cameras}
    actions = torch.stack(list(rows[ACTION]))[:length - 1].numpy().astype(np.float32)
    proprio = torch.stack(list(rows[STATE])).numpy().astype(np.float32)
    return RobotEpisode(f"lerobot_{index:06d}", seed, actions, proprio, frames)


def load_lerobot_episodes(data_root, task: str, condition: str, cameras, size, max_episodes: int | None = None):
    """(episodes, recording meta) of a task's export; missing or foreign data names the export command."""
    folder = lerobot_dir(data_root, task, condition)
    recording = read_recording(folder, task, condition, data_root)
    missing = [c for c in cameras if c not in recording["cameras"]]
    if missing:
        raise TrainingDataError(f"{folder} has cameras {recording['cameras']}, the learner reads {list(cameras)}: "
                                "collect and export with those cameras")
    dataset = open_dataset(folder, recording["repo_id"], cameras)
    cache = folder / ".roboreel-cache"
    cache.mkdir(exist_ok=True)
    count = dataset.num_episodes if not max_episodes else min(max_episodes, dataset.num_episodes)
    return [read_episode(dataset, i, cameras, size, cache) for i in range(count)], recording
