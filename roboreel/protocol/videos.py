"""Rollout videos (`eval.save_videos=K`): the first K rollouts of each run as MP4, and a contact sheet per cell.

Frames are taken where a rollout runs (the serial job, a worker process, the GPU's sub-envs)
by a `FrameRecorder` that the rollout loop calls after each restore and each step, only in the
sub-envs running a saved rollout, downscaled to at most `MAX_SIDE` pixels. A finished rollout's
frames (`Clip`) travel back to the job beside its record, and the job writes the video: the
policy's cameras side by side with the demo it was shown (`RunVideos`).

What is filmed: the cameras the policy reads, from the observation the env rendered anyway.
A policy that reads no image (the oracle, random, zero, PointPolicy) is filmed by the env's
render camera, which sits at the front camera's pose and is rendered only for saved
rollouts. Filming never steps, seeds or moves the simulation, so a record is the same with or
without videos (tested); a failure to film loses the video, never the record.

Files, beside the run files: `<cell>/videos/run<K>/rollout03_bank023_success.mp4` (the
outcome: success, timeout, policy_error or env_error) and `<cell>/videos/contact_sheet.png`
(first and last frame of every saved rollout of every run, labelled), rewritten after each run.
"""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

log = logging.getLogger("roboreel")
MAX_SIDE = 128  # a frame's longer side: 300 steps x 2 cameras at 128 px is 30 MB a rollout
VIDEOS, SHEET = "videos", "contact_sheet.png"
RENDER_VIEW = "render"  # the name of the render camera's frames (policies that read no image)
SHEET_MIN_HEIGHT = 128  # a sheet's frames are enlarged to at least this (labels stay legible)
NAME = re.compile(r"^rollout(\d+)_bank(\d+)_([a-z_]+)\.mp4$")


def render_camera_size(width: int, height: int) -> dict:
    """The env's render camera at the policy cameras' size, capped at `MAX_SIDE` (ManiSkill's default is 512)."""
    w, h = shrunk_size(int(width), int(height))
    return dict(width=w, height=h)


def shrunk_size(w: int, h: int, max_side: int = MAX_SIDE) -> tuple[int, int]:
    """(w, h) scaled to fit `max_side`, both even (H.264 in yuv420p needs even sides)."""
    s = min(1.0, max_side / max(w, h))
    return max(2, 2 * round(w * s / 2)), max(2, 2 * round(h * s / 2))


def shrink(img: np.ndarray, max_side: int = MAX_SIDE) -> np.ndarray:
    """An (H, W, 3) uint8 frame resized (area) to fit `max_side` with even sides; a copy either way."""
    h, w = img.shape[:2]
    size = shrunk_size(w, h, max_side)
    if size == (w, h):
        return np.array(img, dtype=np.uint8)
    import cv2

    return cv2.resize(np.ascontiguousarray(img), size, interpolation=cv2.INTER_AREA)


@dataclass
class Clip:
    """One saved rollout's frames: view -> (T, H, W, 3) uint8, T = steps + 1 (the start comes first)."""

    rollout: int
    fps: float
    frames: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def num_frames(self) -> int:
        return min((len(v) for v in self.frames.values()), default=0)


class FrameRecorder:
    """Collects the frames of the saved rollouts in each sub-env while they run.

    Args:
        envs: `CPUEnvs` or `GPUEnvs` (their `views(env_idx)` gives the frames).
        save: rollouts 0 .. save-1 of a run are filmed.
        fps: the control rate (one frame a step).
    """

    def __init__(self, envs, save: int, fps: float):
        self.envs, self.save, self.fps = envs, int(save), float(fps)
        self._running: dict[int, tuple[int, dict[str, list]]] = {}  # sub-env -> (rollout, view -> frames)
        self._done: dict[int, Clip] = {}

    def start(self, env_idx: Sequence[int], rollouts: Sequence[int]) -> None:
        """Episodes start in `env_idx`; the saved ones are filmed from their first frame."""
        idx = [i for i, r in zip(env_idx, rollouts, strict=True) if r < self.save]
        for i, r in zip(env_idx, rollouts, strict=True):
            if r < self.save:
                self._running[i] = (r, {})
        self.capture(idx)

    def capture(self, env_idx: Sequence[int]) -> None:
        """One frame of each filmed sub-env among `env_idx` (after a restore or a step)."""
        idx = [i for i in env_idx if i in self._running]
        if not idx:
            return
        try:
            views = self.envs.views(idx)
        except Exception as exc:  # noqa: BLE001  (a video is lost, never a record)
            log.warning("rollout videos: cannot film sub-envs %s (%s); their videos are dropped", idx, exc)
            for i in idx:
                self._running.pop(i, None)
            return
        for b, i in enumerate(idx):
            frames = self._running[i][1]
            for view, batch in views.items():
                frames.setdefault(view, []).append(shrink(batch[b]))

    def finish(self, i: int) -> None:
        """Sub-env i's episode ended: its frames become a clip (kept until `take`)."""
        running = self._running.pop(i, None)
        if running is not None and running[1]:
            rollout, frames = running
            self._done[rollout] = Clip(rollout, self.fps, {k: np.stack(v) for k, v in frames.items()})

    def take(self, rollout: int) -> Clip | None:
        """The finished rollout's clip, handed over once (None for a rollout not filmed)."""
        return self._done.pop(rollout, None)


def outcome_word(record) -> str:
    """success, or the failure reason (timeout, policy_error, env_error)."""
    return "success" if record.success else str(record.failure_reason or "failure")


def video_name(record) -> str:
    return f"rollout{record.rollout:02d}_bank{record.bank_entry:03d}_{outcome_word(record)}.mp4"


def demo_strip(demo, camera: str, height: int) -> tuple[np.ndarray, float]:
    """The demo's frames at `height` (its aspect kept), and its frame rate."""
    dh, dw = demo.size
    w, _ = shrunk_size(round(dw * height / dh), height, max_side=10**6)
    return demo.frames(camera, np.arange(demo.num_frames), size=(height, w)), float(demo.fps)


def side_by_side(clip: Clip, demo: tuple[np.ndarray, float] | None = None) -> np.ndarray:
    """The video's frames: the clip's views side by side, then the demo (each side holds its last frame).

    Both play in real time: the video lasts as long as the longer of the rollout and the demo.
    """
    views = [clip.frames[k] for k in sorted(clip.frames)]
    n = clip.num_frames
    length = n if demo is None else max(n, math.ceil(len(demo[0]) * clip.fps / demo[1]))
    t = np.arange(length)
    panels = [v[np.minimum(t, n - 1)] for v in views]
    if demo is not None:
        frames, fps = demo
        panels.append(frames[np.minimum(np.round(t * fps / clip.fps).astype(int), len(frames) - 1)])
    return np.concatenate(panels, axis=2)


def write_mp4(path: Path, frames: np.ndarray, fps: float) -> Path:
    """Encode (T, H, W, 3) uint8 frames with the demos' encoder; written under a hidden name, then renamed."""
    from roboreel.demos.writer import VideoStream, pick_codec

    tmp = path.with_name(f".{path.name}")
    _, h, w, _ = frames.shape
    stream = VideoStream(tmp, w, h, fps, pick_codec("auto"), crf=23)
    try:
        for frame in frames:
            stream.add(frame)
    finally:
        stream.close()
    tmp.replace(path)
    return path


class RunVideos:
    """The saved rollouts of one run, and the contact sheet of its cell.

    Args:
        cell_dir: `<results_dir>/<label>/<policy>/<task>` (the run files' folder).
        run: the run's index.
    """

    def __init__(self, cell_dir: Path, run: int):
        self.root = Path(cell_dir) / VIDEOS
        self.dir = self.root / f"run{run}"

    def prune(self, recorded: set[int]) -> None:
        """Remove the videos of rollouts the run file does not hold (an overwritten or killed run's)."""
        for path in self.paths():
            if int(NAME.match(path.name).group(1)) not in recorded:
                path.unlink()

    def paths(self) -> list[Path]:
        """This run's videos, by rollout."""
        return sorted(p for p in self.dir.glob("rollout*.mp4") if NAME.match(p.name)) if self.dir.is_dir() else []

    def write(self, record, clip: Clip, demo: tuple[np.ndarray, float] | None) -> Path:
        """The rollout's MP4 (replacing an older one of the same rollout)."""
        self.dir.mkdir(parents=True, exist_ok=True)
        for old in self.dir.glob(f"rollout{record.rollout:02d}_*.mp4"):
            old.unlink()
        return write_mp4(self.dir / video_name(record), side_by_side(clip, demo), clip.fps)

    def sheet(self) -> Path | None:
        """`<cell>/videos/contact_sheet.png` over every run's videos found on disk (None for none)."""
        paths = sorted(self.root.glob("run*/rollout*.mp4"), key=lambda p: (_run_of(p), p.name))
        tiles = [_tile(p) for p in paths if NAME.match(p.name)]
        if not tiles:
            return None
        import imageio.v3 as iio

        out = self.root / SHEET
        tmp = out.with_name(f".{out.name}")
        iio.imwrite(tmp, grid(tiles), extension=".png")
        tmp.replace(out)
        return out


def _run_of(path: Path) -> int:
    return int(path.parent.name[len("run"):]) if path.parent.name[len("run"):].isdigit() else -1


def first_and_last(path: Path) -> tuple[np.ndarray, np.ndarray, int]:
    """A video's first and last frames and its frame count."""
    import av

    first = last = None
    n = 0
    with av.open(str(path)) as container:
        for frame in container.decode(video=0):
            last = frame.to_ndarray(format="rgb24")
            first = last if first is None else first
            n += 1
    return first, last, n


def label(img: np.ndarray, lines: Sequence[str], scale: float = 0.4) -> np.ndarray:
    """`img` under a black strip holding `lines` (white): the label never hides the frame."""
    import cv2

    strip = np.zeros((4 + 14 * len(lines), img.shape[1], 3), np.uint8)
    for k, text in enumerate(lines):
        cv2.putText(strip, text, (3, 13 + 14 * k), cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1, cv2.LINE_AA)
    return np.concatenate([strip, img], axis=0)


def _tile(path: Path, min_height: int = SHEET_MIN_HEIGHT) -> np.ndarray:
    """A saved rollout's first and last frames side by side, enlarged (nearest) to be legible, labelled."""
    first, last, n = first_and_last(path)
    rollout, bank, outcome = NAME.match(path.name).groups()
    k = max(1, math.ceil(min_height / first.shape[0]))
    pair = np.concatenate([first, np.full((first.shape[0], 2, 3), 255, np.uint8), last], axis=1)
    pair = pair.repeat(k, axis=0).repeat(k, axis=1)
    return label(pair, [f"{path.parent.name} rollout {int(rollout)} bank {int(bank)}", f"{outcome}, {n} frames"])


def grid(tiles: list[np.ndarray], columns: int = 4, pad: int = 4) -> np.ndarray:
    """Tiles (any sizes) on a white canvas, `columns` to a row."""
    h, w = max(t.shape[0] for t in tiles) + pad, max(t.shape[1] for t in tiles) + pad
    rows, cols = math.ceil(len(tiles) / columns), min(columns, len(tiles))
    canvas = np.full((rows * h + pad, cols * w + pad, 3), 255, np.uint8)
    for k, t in enumerate(tiles):
        y, x = pad + (k // columns) * h, pad + (k % columns) * w
        canvas[y:y + t.shape[0], x:x + t.shape[1]] = t
    return canvas


def saved_videos(cfg: DictConfig) -> int:
    """`eval.save_videos`: how many rollouts of a run are filmed (0 when the config predates the key)."""
    return int(OmegaConf.select(cfg, "eval.save_videos", default=0) or 0)
