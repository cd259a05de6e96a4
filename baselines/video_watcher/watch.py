"""What a demo video shows the cube doing, read from its pixels alone: lifted off the table, or slid along it.

The cube is the one blue thing in the clean scene (the table is wood, the robot white and
grey), so a pixel is the cube's where its blue channel exceeds both red and green by
`BLUE_MARGIN`. Per camera, the cube is at its pixels' mean column and its bottom edge (their
90th-percentile row: the hand comes from above, so the bottom is the last part it hides),
at the video's start (the median over its first `END_FRAMES` frames, before the hand
arrives) and at its end (the last `END_FRAMES`: the demo's still hold after the task is done).

The rule stands on the rig's geometry, not on any one video. Every rig camera looks down at
the table with no roll, so a cube rising moves straight up its image, in every camera; a
cube sliding along the table moves sideways in some camera: the side cameras' horizontal
image axes are at right angles (``left`` and ``right`` stand 45 degrees either side of the
table's axis), so a push of d metres moves the cube at least d / sqrt(2) sideways in one of
them, whatever its direction. Up and down alone do not tell the two apart: a push towards
the robot moves the cube up the front images too, further than a lift. Hence, over the
cameras that see the cube at both ends:

* slid: in some camera the cube moved sideways by more than `SLIDE_MIN` of the frame's width;
* lifted: in none, and its bottom edge rose by more than `RISE_MIN` of the height in every one;
* nothing: neither (no cube seen, a still cube, a blank video).

Measured on the 128 x 128 stand-ins of both tasks, four cameras (ids 0-3, where the
thresholds were set, and the evaluation's 80-99, all 48 told right): a lift moves the cube at
most 0.03 of the width sideways in any camera and raises its bottom edge 0.027-0.066 in every
one; a push moves it 0.10-0.13 sideways in the camera that sees it most.

Only `Demo.frames`, `Demo.num_frames` and `Demo.cameras` are read: never the demo's task,
path, metadata, keyframes or keypoints.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

BLUE_MARGIN = 30     # 0-255: a cube pixel's blue above its red and its green
MIN_PIXELS = 0.001   # of the frame: blue below which a frame shows no cube (16 pixels at 128 x 128)
END_FRAMES = 5       # frames at each end of the video whose positions make its start and end
SLIDE_MIN = 0.05     # of the width: sideways motion that only a push makes (a lift's most x 1.7, a push's least / 2)
RISE_MIN = 0.015     # of the height: the rise of the bottom edge a lift makes in every camera (about half its least)
LIFTED, SLID = "lifted", "slid"


@dataclass(frozen=True)
class CubeMotion:
    """The cube's motion in one camera, from the video's start to its end, in fractions of the frame.

    Attributes:
        camera: the camera's name.
        seen: whether the cube was seen at both ends.
        sideways: |horizontal displacement| / width.
        rise: upward displacement of its bottom edge / height (negative: it went down the image).
    """

    camera: str
    seen: bool
    sideways: float = 0.0
    rise: float = 0.0


@dataclass(frozen=True)
class Sighting:
    """What the video showed: `LIFTED`, `SLID` or None, and the per-camera motions it rests on."""

    verdict: str | None
    motions: tuple[CubeMotion, ...]

    def notes(self) -> dict:
        """JSON values for a rollout's policy_info."""
        return {"saw": self.verdict or "nothing",
                "motion": {m.camera: [round(m.sideways, 4), round(m.rise, 4)] if m.seen else None
                           for m in self.motions}}


def cube_positions(frames: np.ndarray) -> np.ndarray:
    """(N, 2) where each frame shows the cube: its pixels' mean column and bottom edge, in fractions
    of width and height; NaN where less than `MIN_PIXELS` of the frame is blue."""
    rgb = frames.astype(np.int16)
    mask = rgb[..., 2] - np.maximum(rgb[..., 0], rgb[..., 1]) > BLUE_MARGIN
    h, w = mask.shape[1:]
    out = np.full((len(mask), 2), np.nan)
    for i, frame in enumerate(mask):
        rows, cols = np.nonzero(frame)
        if len(rows) >= max(1, MIN_PIXELS * h * w):
            out[i] = (cols.mean() + 0.5) / w, (np.percentile(rows, 90) + 0.5) / h
    return out


def cube_motion(demo, camera: str) -> CubeMotion:
    """The cube's motion in `camera` of `demo`, start to end (`CubeMotion`)."""
    n = int(demo.num_frames)
    k = min(END_FRAMES, max(1, n // 2))
    ids = [*range(k), *range(n - k, n)]
    positions = cube_positions(demo.frames(camera, ids))
    start, end = positions[:k], positions[k:]
    if np.isnan(start).all() or np.isnan(end).all():
        return CubeMotion(camera, seen=False)
    (x0, y0), (x1, y1) = np.nanmedian(start, axis=0), np.nanmedian(end, axis=0)
    return CubeMotion(camera, seen=True, sideways=float(abs(x1 - x0)), rise=float(y0 - y1))


def watch(demo, cameras: Sequence[str]) -> Sighting:
    """What `demo` shows the cube doing, from `cameras` (see the module docstring for the rule).

    Raises:
        ValueError: the demo lacks one of `cameras`.
    """
    missing = [c for c in cameras if c not in demo.cameras]
    if missing:
        raise ValueError(f"the video watcher reads cameras {list(cameras)}; this demo has {demo.cameras} "
                         f"(render stand-ins with demos.synth.cameras including {missing})")
    motions = tuple(cube_motion(demo, c) for c in cameras)
    seen = [m for m in motions if m.seen]
    if not seen:
        return Sighting(None, motions)
    if max(m.sideways for m in seen) > SLIDE_MIN:
        return Sighting(SLID, motions)
    if min(m.rise for m in seen) > RISE_MIN:
        return Sighting(LIFTED, motions)
    return Sighting(None, motions)
