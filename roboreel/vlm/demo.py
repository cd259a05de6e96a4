"""Requests about one demonstration video: its name, the frames shown, where answers live."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from roboreel.demos.frames import uniform_indices


def video_name(demo, camera: str) -> str:
    """A stable name of a demo's camera video (stand-ins and real videos never share one)."""
    kind = "stand-in" if demo.stand_in else "real"
    return f"{demo.task}/{demo.condition}/{demo.demo_id:03d}/{camera}:{kind}"


def cache_file(demo, purpose: str, cache_dir: str | None) -> Path:
    """``<demo>/<purpose>.vlm.json``, or under `cache_dir` when the dataset is read-only."""
    if cache_dir is None:
        return demo.path / f"{purpose}.vlm.json"
    return Path(cache_dir).expanduser() / demo.task / demo.condition / f"{demo.demo_id:03d}.{purpose}.vlm.json"


def sampled_frames(
    num_frames: int, fps: float, sample_fps: float = 2.0, max_frames: int | None = None
) -> np.ndarray:
    """Indices of the frames shown to a VLM: about `sample_fps`, both ends included.

    ``floor((T - 1) / fps * sample_fps) + 1`` frames spread evenly over the whole video (the
    end state is where the task's goal is reached), at most `max_frames`.
    """
    count = int(np.floor((num_frames - 1) / fps * sample_fps + 1e-9)) + 1
    if max_frames is not None:
        count = min(count, max_frames)
    return np.unique(uniform_indices(num_frames, max(count, 1)))
