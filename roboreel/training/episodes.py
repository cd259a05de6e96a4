"""One robot episode as the learners read it, and what reading it needs: the data errors, the
image and depth resizes that training and evaluation share, the ``.npy`` frame cache, and a
collected episode (``trajectory.h5`` + one MP4 per camera) loaded at the learner's size.
`roboreel.training.data` builds the training set from these; `roboreel.training.lerobot_data`
reads the same episodes from their LeRobot export.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from roboreel.collect.record import read_meta
from roboreel.seeds import BANK_SEED_START, in_range

CONTROL_MODE = "pd_joint_pos"


class TrainingDataError(FileNotFoundError):
    """Training data is missing or unusable; the message names the command that makes it."""


class LeakageError(ValueError):
    """A training loader was handed evaluation data (a bank seed or an eval demo id)."""


def collect_command(task: str, condition: str, size: tuple[int, int], cameras, depth: bool = False) -> str:
    h, w = size
    return (f"python -m roboreel.collect task={task} distract={str(condition == 'WD').lower()} n=100 "
            f"width={w} height={h} cameras={','.join(cameras)}" + (" depth=true" if depth else ""))


def resize_images(images: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """(N, H, W, 3) uint8 to (N, h, w, 3) with area interpolation: the one resize that
    training data and evaluation observations both go through."""
    import cv2

    h, w = size
    if images.shape[1:3] == (h, w):
        return np.ascontiguousarray(images)
    return np.stack([cv2.resize(im, (w, h), interpolation=cv2.INTER_AREA) for im in images])


def resize_depth(depth: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """(N, H, W) metres to (N, h, w), nearest (averaging would invent depth across edges)."""
    import cv2

    h, w = size
    if depth.shape[1:3] == (h, w):
        return np.ascontiguousarray(depth, dtype=np.float32)
    return np.stack([cv2.resize(d, (w, h), interpolation=cv2.INTER_NEAREST) for d in depth.astype(np.float32)])


def prompt_indices(num_frames: int, count: int, rng: np.random.Generator | None = None) -> np.ndarray:
    """`count` frame indices spread over a video: one per equal segment, at its centre
    (evaluation) or uniformly inside it (training, with `rng`)."""
    edges = np.linspace(0, num_frames, count + 1)
    if rng is None:
        pos = (edges[:-1] + edges[1:]) / 2
    else:
        pos = rng.uniform(edges[:-1], edges[1:])
    return np.clip(pos.astype(np.int64), 0, num_frames - 1)


def cached_array(path: Path, make) -> np.ndarray:
    """The array at `path` (memory-mapped), made by `make()` and written atomically if absent."""
    if path.is_file():
        try:
            return np.load(path, mmap_mode="r")
        except ValueError:
            path.unlink()  # a cache from an older numpy or a torn copy: rebuilt below
    arr = make()
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:  # a file object: np.save would append ".npy" to a name
        np.save(f, arr)
    os.replace(tmp, path)
    return np.load(path, mmap_mode="r")


@dataclass
class RobotEpisode:
    """One collected trajectory: T actions, T+1 proprio states and frames per camera."""

    name: str
    seed: int
    actions: np.ndarray
    proprio: np.ndarray
    frames: dict[str, np.ndarray]
    depth: dict[str, np.ndarray] = field(default_factory=dict)  # camera -> (T+1, h, w) metres

    @property
    def steps(self) -> int:
        return len(self.actions)


def load_robot_depth(folder: Path, meta: dict, cameras, size) -> dict[str, np.ndarray]:
    """Each camera's recorded depth at `size` (cached beside it), for a learner that reads depth."""
    from roboreel.demos.layout import depth_name

    if not meta.get("depth"):
        raise TrainingDataError(f"{folder} was collected without depth, which this learner reads; collect "
                                f"into another folder: {collect_command(meta['task'], meta['condition'], (meta['height'], meta['width']), meta['cameras'], depth=True)}")
    h, w = size

    def read(cam):
        with np.load(folder / depth_name(cam)) as z:
            return resize_depth(z["depth"].astype(np.float32) / 1000.0, size)

    return {cam: cached_array(folder / f".{cam}-depth-{h}x{w}.npy", lambda c=cam: read(c)) for cam in cameras}


def load_robot_episode(folder: Path, cameras, size: tuple[int, int], depth_cameras=()) -> RobotEpisode:
    import h5py

    from roboreel.demos.dataset import decode_frames

    meta = read_meta(folder)
    if in_range(int(meta["seed"]), BANK_SEED_START):
        raise LeakageError(f"{folder}: seed {meta['seed']} is an evaluation bank seed; "
                           "training data must come from roboreel.collect's own seed range")
    with h5py.File(folder / "trajectory.h5", "r") as f:
        actions = f["traj_0/actions"][()].astype(np.float32)
        proprio = f["traj_0/obs/proprio"][()].astype(np.float32)
    h, w = size
    frames = {}
    for cam in cameras:
        def decode(cam=cam):
            got = decode_frames(folder / f"{cam}.mp4", set(range(len(proprio))), (meta["height"], meta["width"]))
            if len(got) != len(proprio):
                raise TrainingDataError(f"{folder / cam}.mp4 holds {len(got)} of {len(proprio)} frames; "
                                        "delete the episode and collect again")
            return resize_images(np.stack([got[i] for i in range(len(proprio))]), size)

        frames[cam] = cached_array(folder / f".{cam}-{h}x{w}.npy", decode)
    depth = load_robot_depth(folder, meta, depth_cameras, size) if depth_cameras else {}
    return RobotEpisode(folder.name, int(meta["seed"]), actions, proprio, frames, depth)
