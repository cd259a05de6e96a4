"""Write one demonstration in the RoboReel layout (see `roboreel.demos.layout`).

`DemoWriter` streams frames into the encoders as they arrive (no video is held in
memory) inside a temporary folder beside the final one, and renames it into place on
`close()`: a generator killed half-way leaves only a dot folder that readers ignore.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from fractions import Fraction
from pathlib import Path

import numpy as np

from roboreel.demos.layout import (
    CALIBRATION,
    CAMERAS,
    FPS,
    KEYFRAMES,
    KEYPOINTS,
    LAYOUT_VERSION,
    META,
    TIMESTAMPS,
    check_cameras,
    demo_dir,
    depth_name,
    video_name,
)


def pick_codec(codec: str = "auto") -> str:
    """The video encoder to use: libx264 where FFmpeg has it, else mpeg4 (always built in)."""
    import av

    if codec != "auto":
        return codec
    try:
        av.codec.Codec("libx264", "w")
        return "libx264"
    except Exception:  # PyAV raises different types across versions
        return "mpeg4"


class VideoStream:
    """One camera's MP4 being encoded frame by frame."""

    def __init__(self, path: Path, width: int, height: int, fps: float, codec: str, crf: int):
        import av

        self.container = av.open(str(path), mode="w")
        rate = Fraction(fps).limit_denominator(1001)
        options = {"crf": str(crf), "preset": "veryfast"} if codec == "libx264" else {}
        self.stream = self.container.add_stream(codec, rate=rate, options=options)
        self.stream.width, self.stream.height = width, height
        self.stream.pix_fmt = "yuv420p"
        self.stream.time_base = 1 / rate
        if codec != "libx264":
            # mpeg4 has no CRF; a generous bit rate keeps the stand-in frames crisp.
            self.stream.bit_rate = int(max(2e6, width * height * float(rate) * 0.3))
        self.count = 0

    def add(self, rgb: np.ndarray) -> None:
        import av

        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")
        frame.pts = self.count
        self.container.mux(self.stream.encode(frame))
        self.count += 1

    def close(self) -> None:
        try:
            self.container.mux(self.stream.encode(None))  # flush delayed frames
        finally:
            self.container.close()


def depth_to_mm(depth: np.ndarray) -> np.ndarray:
    """Metres (float) to uint16 millimetres; invalid, non-positive or NaN readings become 0."""
    d = np.asarray(depth, dtype=np.float64) * 1000.0
    d = np.where(np.isfinite(d) & (d > 0), np.rint(d), 0.0)
    return np.clip(d, 0, np.iinfo(np.uint16).max).astype(np.uint16)


class DemoWriter:
    """Writes one demo folder: videos, depth, timestamps, meta, keyframes, keypoints.

    Use as a context manager (an exception inside the block discards the demo), or call
    `close()` to commit and `abort()` to discard.

    Args:
        root: dataset root (`data.root`).
        task: task name.
        condition: "ND", "WD" or "PD".
        demo_id: demo id (0-99 in the paper's set).
        fps: frame rate written to the videos and meta.json.
        cameras: cameras given to every `add_frame` call.
        stand_in: True for demos rendered from the simulator (shown in every output).
        source: where the demo comes from, e.g. "roboreel.demos.synth 0.1.0".
        codec: "auto" (libx264, else mpeg4), or an FFmpeg encoder name.
        crf: libx264 quality (lower is better; 18 is visually lossless).
        overwrite: replace an existing demo folder instead of raising FileExistsError.
    """

    def __init__(
        self,
        root: str | Path,
        task: str,
        condition: str,
        demo_id: int,
        fps: float = FPS,
        cameras: Sequence[str] = CAMERAS,
        stand_in: bool = True,
        source: str = "unknown",
        *,
        codec: str = "auto",
        crf: int = 18,
        overwrite: bool = False,
    ):
        self.final_dir = demo_dir(root, task, condition, demo_id)
        if self.final_dir.exists() and not overwrite:
            raise FileExistsError(f"demo exists: {self.final_dir} (pass overwrite=True)")
        self.meta = {
            "layout_version": LAYOUT_VERSION,
            "task": task,
            "condition": condition,
            "demo_id": int(demo_id),
            "fps": float(fps),
            "cameras": list(check_cameras(cameras)),
            "stand_in": bool(stand_in),
            "source": str(source),
        }
        self.codec, self.crf, self.overwrite = pick_codec(codec), crf, overwrite
        self.final_dir.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = Path(
            tempfile.mkdtemp(prefix=f".tmp-{int(demo_id):03d}-", dir=self.final_dir.parent)
        )
        self.tmp.chmod(0o755)  # mkdtemp makes it private; the renamed demo must be readable
        self.videos: dict[str, VideoStream] = {}
        self.depth_files: dict[str, object] = {}
        self.times: dict[str, list[float]] = {c: [] for c in self.meta["cameras"]}
        self.size: tuple[int, int] | None = None  # (height, width) fixed by the first frame
        self.keyframes: dict | None = None
        self.keypoints: dict[str, np.ndarray] | None = None
        self.closed = False

    @property
    def num_frames(self) -> int:
        """Frames added so far."""
        return len(self.times[self.meta["cameras"][0]])

    def _start(self, rgb: Mapping[str, np.ndarray], depth: Mapping[str, np.ndarray]) -> None:
        """Open the encoders and depth files once the first frame fixes the size."""
        h, w = np.asarray(rgb[self.meta["cameras"][0]]).shape[:2]
        if h % 2 or w % 2:
            raise ValueError(f"frame size {w}x{h}: H.264/yuv420p needs even width and height")
        unknown = sorted(set(depth) - set(self.meta["cameras"]))
        if unknown:
            raise ValueError(f"depth for cameras {unknown} not among {self.meta['cameras']}")
        self.size = (h, w)
        for cam in self.meta["cameras"]:
            path = self.tmp / video_name(cam)
            self.videos[cam] = VideoStream(path, w, h, self.meta["fps"], self.codec, self.crf)
        # Depth goes to raw files first and is packed at close, so memory stays flat.
        for cam in depth:
            self.depth_files[cam] = open(self.tmp / f"{cam}_depth.u16", "wb")

    def add_frame(
        self,
        rgb: Mapping[str, np.ndarray],
        depth: Mapping[str, np.ndarray] | None = None,
        t: float | Mapping[str, float] | None = None,
    ) -> None:
        """Append one synchronised frame of every camera.

        Args:
            rgb: camera -> (H, W, 3) uint8 RGB, for exactly the writer's cameras.
            depth: camera -> (H, W) float depth in metres, for the same cameras on every
                call (the first call decides which cameras have depth), or None.
            t: capture time in seconds, one for all cameras or one per camera; None means
                ``frame_index / fps``.
        """
        if self.closed:
            raise RuntimeError("add_frame after close/abort")
        depth = dict(depth or {})
        if set(rgb) != set(self.meta["cameras"]):
            raise ValueError(f"rgb cameras {sorted(rgb)} != writer cameras {self.meta['cameras']}")
        if self.size is None:
            self._start(rgb, depth)
        if set(depth) != set(self.depth_files):
            raise ValueError(
                f"depth cameras {sorted(depth)} != first frame's {sorted(self.depth_files)}"
            )
        for cam in self.meta["cameras"]:
            img = np.asarray(rgb[cam])
            if img.shape != (*self.size, 3) or img.dtype != np.uint8:
                raise ValueError(
                    f"{cam}: expected {(*self.size, 3)} uint8, got {img.shape} {img.dtype}"
                )
            self.videos[cam].add(img)
        for cam, d in depth.items():
            if np.shape(d) != self.size:
                raise ValueError(f"{cam} depth: expected {self.size}, got {np.shape(d)}")
            self.depth_files[cam].write(depth_to_mm(d).tobytes())
        default_t = self.num_frames / self.meta["fps"]
        for cam in self.meta["cameras"]:
            tc = t.get(cam, default_t) if isinstance(t, Mapping) else t
            self.times[cam].append(float(default_t if tc is None else tc))

    def set_keyframes(
        self,
        keyframes: Sequence[int],
        source: str = "ground_truth",
        events: Sequence[Mapping] | None = None,
    ) -> None:
        """Record annotated keyframes (validated against the frame count at close).

        Args:
            keyframes: frame indices.
            source: "ground_truth" or "vlm:<model>".
            events: optional ``{"frame": int, "event": str}`` records (e.g. "grasp").
        """
        events = [{"frame": int(e["frame"]), "event": str(e["event"])} for e in events or []]
        self.keyframes = {
            "keyframes": sorted(set(int(k) for k in keyframes)),
            "source": source,
            "events": events,
        }

    def set_keypoints(
        self,
        points_3d: np.ndarray,
        names: Sequence[str],
        points_2d: Mapping[str, np.ndarray] | None = None,
        visible: Mapping[str, np.ndarray] | None = None,
        kinds: Sequence[str] | None = None,
    ) -> None:
        """Record keypoint tracks (the PD condition).

        Args:
            points_3d: (T, K, 3) metres in the world frame of cameras.json.
            names: (K,) keypoint names.
            points_2d: camera -> (T, K, 2) pixel coordinates.
            visible: camera -> (T, K) visibility flags.
            kinds: (K,) "hand" or "object".
        """
        p3 = np.asarray(points_3d, dtype=np.float32)
        if p3.ndim != 3 or p3.shape[2] != 3 or p3.shape[1] != len(names):
            raise ValueError(f"points_3d must be (T, {len(names)}, 3), got {p3.shape}")
        arrays = {"points_3d": p3, "names": np.asarray(list(names), dtype=str)}
        if kinds is not None:
            bad = sorted(set(kinds) - {"hand", "object"})
            if bad or len(kinds) != len(names):
                raise ValueError(f"kinds must be {len(names)} of 'hand'/'object', bad: {bad}")
            arrays["kinds"] = np.asarray(list(kinds), dtype=str)
        for cam, p in (points_2d or {}).items():
            arrays[f"{check_cameras([cam])[0]}_2d"] = np.asarray(p, dtype=np.float32)
        for cam, v in (visible or {}).items():
            arrays[f"visible_{check_cameras([cam])[0]}"] = np.asarray(v, dtype=bool)
        for key, a in arrays.items():
            if key not in ("names", "kinds") and a.shape[:2] != p3.shape[:2]:
                raise ValueError(f"{key} must start with shape {p3.shape[:2]}, got {a.shape}")
        self.keypoints = arrays

    def _finish_files(self) -> None:
        """Close the encoders and write every file into the temporary folder."""
        n, (h, w) = self.num_frames, self.size
        for video in self.videos.values():
            video.close()
        for cam, f in self.depth_files.items():
            f.close()
            raw = self.tmp / f"{cam}_depth.u16"
            stack = np.memmap(raw, dtype=np.uint16, mode="r", shape=(n, h, w))
            np.savez_compressed(self.tmp / depth_name(cam), depth=stack)
            del stack
            raw.unlink()
        (self.tmp / TIMESTAMPS).write_text(json.dumps(self.times))
        if self.keyframes is not None:
            bad = [k for k in self.keyframes["keyframes"] if not 0 <= k < n]
            if bad:
                raise ValueError(f"keyframes {bad} outside [0, {n - 1}]")
            (self.tmp / KEYFRAMES).write_text(json.dumps(self.keyframes, indent=1))
        if self.keypoints is not None:
            if len(self.keypoints["points_3d"]) != n:
                raise ValueError(
                    f"keypoints cover {len(self.keypoints['points_3d'])} frames, video {n}"
                )
            np.savez_compressed(self.tmp / KEYPOINTS, **self.keypoints)
        meta = {**self.meta, "width": w, "height": h, "num_frames": n}
        meta |= {"depth_cameras": sorted(self.depth_files), "codec": self.codec}
        meta["created"] = datetime.now(UTC).isoformat(timespec="seconds")
        (self.tmp / META).write_text(json.dumps(meta, indent=1))

    def close(self) -> Path:
        """Finish every file and move the demo into place; returns its folder.

        Raises:
            ValueError: no frames were added, or keyframes/keypoints do not fit the video.
        """
        if self.closed:
            return self.final_dir
        if self.num_frames == 0:
            self.abort()
            raise ValueError(f"no frames were added to {self.final_dir}")
        try:
            self._finish_files()
            self._commit()
        except BaseException:
            self.abort()
            raise
        self.closed = True
        return self.final_dir

    def _commit(self) -> None:
        """Rename the finished temporary folder into place (replacing an old demo if allowed)."""
        old = None
        if self.final_dir.exists():
            if not self.overwrite:
                raise FileExistsError(f"demo appeared while writing: {self.final_dir}")
            old = self.final_dir.with_name(f".old-{self.tmp.name}")
            self.final_dir.rename(old)
        self.tmp.rename(self.final_dir)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)

    def abort(self) -> None:
        """Discard everything written so far."""
        for video in self.videos.values():
            try:
                video.container.close()
            except Exception:  # best effort while discarding
                pass
        for f in self.depth_files.values():
            f.close()
        self.videos, self.depth_files = {}, {}
        shutil.rmtree(self.tmp, ignore_errors=True)
        self.closed = True

    def __enter__(self) -> DemoWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def write_calibration(
    root: str | Path,
    cameras: Mapping[str, Mapping],
    world_frame: str = "table",
) -> Path:
    """Write ``<root>/cameras.json`` (OpenCV camera axes).

    Args:
        root: dataset root.
        cameras: camera -> {"width", "height", "K" (3x3), "cam_to_world" (4x4 or None)}.
        world_frame: a name for the world frame the extrinsics and keypoints use.

    Returns:
        The path written.
    """
    out = {}
    for cam, c in cameras.items():
        K = np.asarray(c["K"], dtype=float)
        T = None if c.get("cam_to_world") is None else np.asarray(c["cam_to_world"], dtype=float)
        if K.shape != (3, 3) or (T is not None and T.shape != (4, 4)):
            raise ValueError(f"{cam}: K must be 3x3 and cam_to_world 4x4 or None")
        out[check_cameras([cam])[0]] = {
            "width": int(c["width"]),
            "height": int(c["height"]),
            "K": K.tolist(),
            "cam_to_world": None if T is None else T.tolist(),
        }
    path = Path(root) / CALIBRATION
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{CALIBRATION}.tmp")
    tmp.write_text(
        json.dumps({"world_frame": world_frame, "convention": "opencv", "cameras": out}, indent=1)
    )
    tmp.replace(path)
    return path
