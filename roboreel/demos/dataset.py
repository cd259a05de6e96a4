"""Read RoboReel demonstrations (layout in `roboreel.demos.layout`).

`DemoDataset` is one task x condition x split; `Demo` one demonstration. Frames are
decoded on request with PyAV, sequentially up to the last requested index, keeping only
the requested frames, so a policy that wants 32 frames never holds a whole video.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from roboreel.demos.layout import (
    CALIBRATION,
    KEYFRAMES,
    KEYPOINTS,
    LAYOUT_DOC,
    META,
    TIMESTAMPS,
    DemoDataError,
    check_cameras,
    check_condition,
    check_dataset,
    demo_dir,
    depth_name,
    fix_hint,
    format_ids,
    read_json,
    split_ids,
    video_name,
)


@dataclass
class Keypoints:
    """Keypoint tracks of one demo (the PD condition).

    Attributes:
        names: (K,) keypoint names.
        points_3d: (T, K, 3) float32 metres, world frame of cameras.json.
        kinds: (K,) "hand"/"object", or None when the dataset does not say.
        points_2d: camera -> (T, K, 2) float32 pixels.
        visible: camera -> (T, K) bool.
    """

    names: list[str]
    points_3d: np.ndarray
    kinds: list[str] | None = None
    points_2d: dict[str, np.ndarray] = field(default_factory=dict)
    visible: dict[str, np.ndarray] = field(default_factory=dict)


def check_indices(indices: Iterable[int], num_frames: int) -> np.ndarray:
    """Frame indices as an int64 array, or IndexError naming those outside the video."""
    idx = np.asarray(list(indices) if not isinstance(indices, np.ndarray) else indices)
    if idx.size and not np.issubdtype(idx.dtype, np.integer):
        raise TypeError(f"frame indices must be integers, got dtype {idx.dtype}")
    idx = idx.astype(np.int64).reshape(-1)
    bad = idx[(idx < 0) | (idx >= num_frames)]
    if bad.size:
        raise IndexError(f"frame indices {sorted(set(bad.tolist()))} outside [0, {num_frames - 1}]")
    return idx


class Demo:
    """One demonstration folder.

    Args:
        path: the demo folder, ``<root>/<task>/<condition>/<id:03d>``.

    Raises:
        DemoDataError: the folder or its meta.json is missing or unreadable.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.is_dir():
            raise DemoDataError(f"demo folder missing: {self.path} (layout: {LAYOUT_DOC})")
        self.meta: dict = read_json(self.path / META, "demo meta.json")
        for key in ("num_frames", "fps", "cameras", "width", "height"):
            if key not in self.meta:
                raise DemoDataError(f"{self.path / META} lacks {key!r}; regenerate this demo")

    def __repr__(self) -> str:
        tag = " stand-in" if self.stand_in else ""
        return f"Demo({self.path}, {self.num_frames} frames @ {self.fps:g} fps{tag})"

    @property
    def demo_id(self) -> int:
        return int(self.meta.get("demo_id", int(self.path.name)))

    @property
    def task(self) -> str:
        return self.meta.get("task", self.path.parent.parent.name)

    @property
    def condition(self) -> str:
        return self.meta.get("condition", self.path.parent.name)

    @property
    def num_frames(self) -> int:
        return int(self.meta["num_frames"])

    @property
    def fps(self) -> float:
        return float(self.meta["fps"])

    @property
    def stand_in(self) -> bool:
        """True for demos rendered from the simulator; a missing flag counts as stand-in."""
        return bool(self.meta.get("stand_in", True))

    @property
    def cameras(self) -> list[str]:
        return list(self.meta["cameras"])

    @property
    def size(self) -> tuple[int, int]:
        """Stored frame size as (height, width)."""
        return int(self.meta["height"]), int(self.meta["width"])

    @cached_property
    def keyframes(self) -> list[int] | None:
        """Annotated keyframes from keyframes.json, or None where the demo has none."""
        doc = self.keyframes_doc
        return None if doc is None else [int(k) for k in doc["keyframes"]]

    @cached_property
    def keyframes_doc(self) -> dict | None:
        """The whole keyframes.json (keyframes, source, events), or None."""
        path = self.path / KEYFRAMES
        return read_json(path, "keyframes.json") if path.is_file() else None

    @cached_property
    def keypoints(self) -> Keypoints | None:
        """Keypoint tracks from keypoints.npz, or None where the demo has none."""
        path = self.path / KEYPOINTS
        if not path.is_file():
            return None
        with np.load(path, allow_pickle=False) as z:
            kp = Keypoints(
                names=[str(n) for n in z["names"]],
                points_3d=z["points_3d"],
                kinds=[str(k) for k in z["kinds"]] if "kinds" in z else None,
            )
            for key in z.files:
                if key.endswith("_2d"):
                    kp.points_2d[key[: -len("_2d")]] = z[key]
                elif key.startswith("visible_"):
                    kp.visible[key[len("visible_") :]] = z[key]
        return kp

    def _file(self, name: str, what: str) -> Path:
        path = self.path / name
        if not path.is_file():
            raise DemoDataError(
                f"{what} missing: {path}\n" + fix_hint(self.task, self.condition, [self.demo_id], self.path.parents[2])
            )
        return path

    def _check_camera(self, camera: str) -> None:
        if camera not in self.cameras:
            raise DemoDataError(f"camera {camera!r} not in {self.path} (has {self.cameras})")

    def timestamps(self, camera: str) -> np.ndarray:
        """Capture times of a camera's frames, (num_frames,) float64 seconds."""
        self._check_camera(camera)
        times = read_json(self._file(TIMESTAMPS, "timestamps.json"), "timestamps.json")
        if camera not in times or len(times[camera]) != self.num_frames:
            raise DemoDataError(
                f"{self.path / TIMESTAMPS}: no {self.num_frames} times for {camera}"
            )
        return np.asarray(times[camera], dtype=np.float64)

    def frames(
        self,
        camera: str,
        indices: Sequence[int] | np.ndarray,
        size: tuple[int, int] | None = None,
    ) -> np.ndarray:
        """Decode the requested frames of one camera.

        Args:
            camera: which camera's video.
            indices: frame indices in any order, repeats allowed; the output follows it.
            size: (height, width) to resize to (area interpolation), or None for stored size.

        Returns:
            (N, H, W, 3) uint8 RGB.

        Raises:
            IndexError: an index outside [0, num_frames - 1].
            DemoDataError: the video is missing or shorter than meta.json says.
        """
        self._check_camera(camera)
        idx = check_indices(indices, self.num_frames)
        h, w = size if size is not None else self.size
        if idx.size == 0:
            return np.zeros((0, h, w, 3), np.uint8)
        wanted = set(idx.tolist())
        got = decode_frames(self._file(video_name(camera), f"{camera} video"), wanted, (h, w))
        lost = sorted(wanted - set(got))
        if lost:
            raise DemoDataError(
                f"{self.path / video_name(camera)} ends before frames {format_ids(lost)} "
                f"(meta.json says {self.num_frames} frames); regenerate this demo"
            )
        return np.stack([got[i] for i in idx.tolist()])

    def depth(self, camera: str, indices: Sequence[int] | np.ndarray) -> np.ndarray:
        """Depth of the requested frames, (N, H, W) float32 metres; 0 means no reading."""
        self._check_camera(camera)
        idx = check_indices(indices, self.num_frames)
        with np.load(self._file(depth_name(camera), f"{camera} depth"), allow_pickle=False) as z:
            mm = z["depth"]
        return mm[idx].astype(np.float32) / 1000.0


def decode_frames(path: Path, wanted: set[int], size: tuple[int, int]) -> dict[int, np.ndarray]:
    """Decode a video from the start, stopping after the largest wanted index.

    Returns:
        index -> (H, W, 3) uint8 RGB for the wanted indices the video holds.
    """
    import av

    last, out = max(wanted), {}
    h, w = size
    try:
        with av.open(str(path)) as container:
            for i, frame in enumerate(container.decode(video=0)):
                if i in wanted:
                    # Resizing inside swscale avoids a full-size RGB copy per kept frame.
                    out[i] = frame.to_ndarray(
                        format="rgb24", width=w, height=h, interpolation="AREA"
                    )
                if i >= last:
                    break
    except av.error.FFmpegError as e:
        raise DemoDataError(f"cannot decode {path}: {e}; regenerate this demo") from e
    return out


class BlankDemo:
    """The `eval.demo=blank` ablation: a demo's length, rate, cameras and size, but black frames.

    Nothing of the real video gets through: frames and depth are zeros, and there are no
    keyframes or keypoint tracks (they are read off the video). A policy that scores as
    well shown this has not used the video.
    """

    keyframes = keyframes_doc = keypoints = None

    def __init__(self, demo: Demo):
        self._demo = demo
        self.path, self.meta = demo.path, dict(demo.meta, blank=True)

    def __repr__(self) -> str:
        return f"BlankDemo({self._demo!r})"

    def __getattr__(self, name: str):
        if name in ("demo_id", "task", "condition", "num_frames", "fps", "stand_in", "cameras", "size", "timestamps"):
            return getattr(self._demo, name)
        raise AttributeError(f"a blank demo has no {name!r}")

    def frames(self, camera: str, indices, size: tuple[int, int] | None = None) -> np.ndarray:
        self._demo._check_camera(camera)
        idx = check_indices(indices, self.num_frames)
        h, w = size if size is not None else self.size
        return np.zeros((idx.size, h, w, 3), np.uint8)

    def depth(self, camera: str, indices) -> np.ndarray:
        self._demo._check_camera(camera)
        h, w = self.size
        return np.zeros((check_indices(indices, self.num_frames).size, h, w), np.float32)


class DemoDataset:
    """The demos of one task, condition and split.

    Indexing is by demo id, not position: ``dataset[80]`` is demo 80 of the eval split.

    Args:
        root: dataset root (`data.root`).
        task: task name.
        condition: "ND", "WD" or "PD" (the ED suite reads WD).
        split: "train" (0-79), "eval" (80-99), "all", or an explicit list of ids.
        cameras: cameras whose videos must exist (checked up front).
        check: verify every demo's files at construction (one DemoDataError listing all).
    """

    def __init__(
        self,
        root: str | Path,
        task: str,
        condition: str,
        split: str | Iterable[int] = "eval",
        cameras: Sequence[str] = ("front",),
        check: bool = True,
    ):
        self.root, self.task = Path(root), task
        self.condition = check_condition(condition)
        self.cameras = check_cameras(cameras)
        self.split = split if isinstance(split, str) else "custom"
        self.ids = split_ids(split) if isinstance(split, str) else sorted(set(map(int, split)))
        if check:
            check_dataset(self.root, task, condition, self.ids, self.cameras)

    def __len__(self) -> int:
        return len(self.ids)

    def __getitem__(self, demo_id: int) -> Demo:
        if int(demo_id) not in self.ids:
            raise KeyError(
                f"demo {demo_id} is not in the {self.split} split of {self.task}/{self.condition} "
                f"(ids {format_ids(self.ids)})"
            )
        return Demo(demo_dir(self.root, self.task, self.condition, demo_id))

    def __iter__(self) -> Iterator[Demo]:
        return (self[i] for i in self.ids)

    def __repr__(self) -> str:
        return (
            f"DemoDataset({self.root}, task={self.task}, condition={self.condition}, "
            f"split={self.split}, ids={format_ids(self.ids)})"
        )


def load_calibration(root: str | Path) -> dict[str, dict]:
    """Read ``<root>/cameras.json``.

    Returns:
        camera -> {"width", "height", "K" (3, 3) array, "cam_to_world" (4, 4) array or None}.
    """
    doc = read_json(Path(root) / CALIBRATION, "camera calibration cameras.json")
    out = {}
    for cam, c in doc.get("cameras", {}).items():
        T = c.get("cam_to_world")
        out[cam] = {
            "width": int(c["width"]),
            "height": int(c["height"]),
            "K": np.asarray(c["K"], dtype=np.float64),
            "cam_to_world": None if T is None else np.asarray(T, dtype=np.float64),
        }
    return out
