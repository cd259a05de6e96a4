"""The on-disk layout of the RoboReel human demonstrations.

The paper's dataset (not downloadable here) and the stand-in set rendered from the
simulator share one layout, so every reader works on either. `data.root` points at
``<root>``::

    <root>/
      cameras.json                       calibration of the fixed rig (see below)
      <task>/<condition>/<demo_id:03d>/  condition in {ND, WD, PD}; demo_id 0..99
        meta.json                        what the demo is (fields below)
        <camera>.mp4                     camera in {egocentric, front, left, right}
        <camera>_depth.npz               optional per camera: key "depth", (T, H, W) uint16 mm
        timestamps.json                  {"<camera>": [t_0, ..., t_{T-1}]} seconds
        keyframes.json                   optional: annotated keyframes
        keypoints.npz                    optional (PD): keypoint tracks
        <step>.vlm.json                  optional: VLM answer caches (roboreel.vlm): keyframes, instruction

Videos: H.264 (yuv420p) RGB MP4, one per camera, all cameras of a demo the same size and
frame count (frame ``i`` of every camera is the same instant); the real set is 1280x720 at
30 fps. A frame's index is its position in the decoded stream; `timestamps.json` holds
its capture time (seconds on a clock shared by the demo's cameras; the stand-in set uses
``i / fps``), one list per camera with ``num_frames`` entries.

Depth: millimetres as uint16, pixel-aligned with the colour frames of the same camera;
0 means no measurement (the RealSense convention).

meta.json::

    {"layout_version": 1, "task": str, "condition": "ND"|"WD"|"PD", "demo_id": int,
     "fps": float, "width": int, "height": int, "num_frames": int,
     "cameras": [str, ...], "depth_cameras": [str, ...], "codec": str,
     "stand_in": bool, "source": str, "created": ISO-8601 UTC}

``stand_in`` is true for demos rendered from the simulator; every output that shows a
demo carries this flag. ``source`` says where the demo came from (a dataset release, or
the generator and its version).

keyframes.json::

    {"keyframes": [int, ...], "source": "ground_truth" | "vlm:<model>",
     "events": [{"frame": int, "event": str}, ...]}

Sorted, unique frame indices in ``[0, num_frames - 1]``. The stand-in generator writes the
oracle's phase changes (grasp, release, ...) as ground truth; the VLM answers of
`roboreel.vlm` live in ``keyframes.vlm.json`` until saved here.

keypoints.npz (PD: DIFT localisation on the first frame, CoTracker tracks, 3-D by the
calibrated rig)::

    points_3d          (T, K, 3) float32, metres, world frame of cameras.json
    names              (K,) str
    kinds              (K,) str, "hand" or "object" (optional)
    <camera>_2d        (T, K, 2) float32 pixels (x right, y down) (optional per camera)
    visible_<camera>   (T, K) bool (optional per camera)

cameras.json (one rig for the whole dataset)::

    {"world_frame": str, "convention": "opencv",
     "cameras": {"<camera>": {"width": int, "height": int, "K": 3x3,
                              "cam_to_world": 4x4 | null}}}

``convention: opencv`` means camera axes x right, y down, z forward. The egocentric camera
is worn on the head, so it has intrinsics but ``cam_to_world`` null.

Splits: ids 0-79 train, 80-99 evaluation, in every task and condition. The ED suite has no
folder of its own: it shows the WD evaluation videos to models trained on ND data.

Writing: `DemoWriter` builds a demo in ``<task>/<condition>/.tmp-<id>-*`` and renames it
into place when complete, so a killed writer leaves no half demo; readers ignore dot
folders, which may be deleted.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable, Sequence
from pathlib import Path

LAYOUT_VERSION = 1
CONDITIONS = ("ND", "WD", "PD")
CAMERAS = ("egocentric", "front", "left", "right")
FPS = 30
WIDTH, HEIGHT = 1280, 720
NUM_DEMOS = 100
SPLIT = {"train": range(0, 80), "eval": range(80, 100)}

META = "meta.json"
TIMESTAMPS = "timestamps.json"
KEYFRAMES = "keyframes.json"
VLM_CACHE = "<step>.vlm.json"  # roboreel.vlm: keyframes.vlm.json, instruction.vlm.json
KEYPOINTS = "keypoints.npz"
CALIBRATION = "cameras.json"

# Where to read the layout in full; named in every data error.
LAYOUT_DOC = "roboreel/demos/LAYOUT.md"


class DemoDataError(FileNotFoundError):
    """Demonstration data is missing or unreadable; the message says what and how to fix it."""


def video_name(camera: str) -> str:
    """File name of a camera's RGB video inside a demo folder."""
    return f"{camera}.mp4"


def depth_name(camera: str) -> str:
    """File name of a camera's depth stack inside a demo folder."""
    return f"{camera}_depth.npz"


def check_condition(condition: str) -> str:
    """Return `condition` if it has a folder in the layout, else raise ValueError."""
    if condition not in CONDITIONS:
        hint = " (ED uses the WD videos)" if condition == "ED" else ""
        raise ValueError(
            f"unknown demo condition {condition!r}{hint}; known: {', '.join(CONDITIONS)}"
        )
    return condition


def check_cameras(cameras: Iterable[str]) -> tuple[str, ...]:
    """Return `cameras` as a tuple if all are cameras of the rig, else raise ValueError."""
    cameras = tuple(cameras)
    unknown = [c for c in cameras if c not in CAMERAS]
    if unknown or not cameras:
        raise ValueError(f"unknown or no cameras {unknown}; known: {', '.join(CAMERAS)}")
    return cameras


def demo_dir(root: str | Path, task: str, condition: str, demo_id: int) -> Path:
    """Folder of one demonstration: ``<root>/<task>/<condition>/<demo_id:03d>``.

    Raises:
        ValueError: unknown condition, or a demo id outside 0..999.
    """
    check_condition(condition)
    if not 0 <= int(demo_id) <= 999:
        raise ValueError(f"demo_id must be in 0..999, got {demo_id}")
    return Path(root) / task / condition / f"{int(demo_id):03d}"


def split_ids(split: str) -> list[int]:
    """Demo ids of a split: "train" is 0-79, "eval" is 80-99, "all" is 0-99."""
    if split == "all":
        return list(range(NUM_DEMOS))
    if split not in SPLIT:
        raise ValueError(f"unknown split {split!r}; known: {', '.join([*SPLIT, 'all'])}")
    return list(SPLIT[split])


def parse_ids(text: str) -> list[int]:
    """Parse an id list such as ``"80-99"``, ``"3,5,7"`` or ``"0-4,90"`` into sorted ids."""
    ids: set[int] = set()
    for part in filter(None, (p.strip() for p in str(text).split(","))):
        m = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if not m:
            raise ValueError(f"bad id list {text!r}: use forms like 80-99 or 3,5,7")
        lo, hi = int(m[1]), int(m[2] if m[2] is not None else m[1])
        if hi < lo:
            raise ValueError(f"bad id range {part!r} in {text!r}: end before start")
        ids.update(range(lo, hi + 1))
    return sorted(ids)


def format_ids(ids: Iterable[int]) -> str:
    """Compact form of ids, the inverse of `parse_ids`: ``[80, 81, 82, 90]`` -> ``"80-82,90"``."""
    ids = sorted(set(int(i) for i in ids))
    runs: list[str] = []
    start = prev = None
    for i in [*ids, None]:
        if start is not None and (i is None or i != prev + 1):
            runs.append(str(start) if start == prev else f"{start}-{prev}")
            start = None
        if i is not None and start is None:
            start = i
        prev = i
    return ",".join(runs)


def required_files(cameras: Sequence[str], depth: bool = False, keypoints: bool = False):
    """Files a demo folder must hold for the given cameras and optional streams."""
    files = [META, TIMESTAMPS, *(video_name(c) for c in cameras)]
    if depth:
        files += [depth_name(c) for c in cameras]
    if keypoints:
        files.append(KEYPOINTS)
    return files


def fix_hint(task: str, condition: str, ids: Iterable[int], root=None) -> str:
    """The two ways to provide missing demos, as a sentence for error messages."""
    where = f" root={root}" if root is not None else ""
    return (
        f"To fix: point data.root=/path/to/roboreel_demos at the real dataset (layout: "
        f"{LAYOUT_DOC}), or generate the stand-in set with\n"
        f"  python -m roboreel.demos synth task={task} condition={condition} "
        f"ids={format_ids(ids)}{where}"
    )


def find_missing(root, task, condition, ids, cameras, depth=False, keypoints=False):
    """Map each demo id with missing files to the list of those files (all, if no folder)."""
    files = required_files(cameras, depth, keypoints)
    missing: dict[int, list[str]] = {}
    for i in ids:
        d = demo_dir(root, task, condition, i)
        lacking = files if not d.is_dir() else [f for f in files if not (d / f).is_file()]
        if lacking:
            missing[int(i)] = list(lacking)
    return missing


def check_dataset(
    root: str | Path,
    task: str,
    condition: str,
    ids: Iterable[int],
    cameras: Sequence[str] = ("front",),
    *,
    depth: bool = False,
    keypoints: bool = False,
    calibration: bool = False,
) -> None:
    """Check that the demos `ids` of one task and condition are complete on disk.

    Args:
        root: the dataset root (`data.root`).
        task: task name, the folder under `root`.
        condition: "ND", "WD" or "PD".
        ids: demo ids that must be present.
        cameras: cameras whose videos must be present.
        depth: also require each camera's depth stack.
        keypoints: also require keypoints.npz.
        calibration: also require ``<root>/cameras.json``.

    Raises:
        DemoDataError: listing every missing demo id or file, and how to provide them.
    """
    cameras = check_cameras(cameras)
    ids = sorted(set(int(i) for i in ids))
    missing = find_missing(root, task, condition, ids, cameras, depth, keypoints)
    no_calib = calibration and not (Path(root) / CALIBRATION).is_file()
    if not missing and not no_calib:
        return
    where = Path(root) / task / condition
    lines = [f"RoboReel demos incomplete in {where} (task={task}, condition={condition}):"]
    if not Path(root).is_dir():
        lines.append(f"  data.root {root} does not exist")
    absent = [i for i, f in missing.items() if not demo_dir(root, task, condition, i).is_dir()]
    if absent:
        lines.append(f"  {len(absent)} of {len(ids)} demos missing: ids {format_ids(absent)}")
    partial = [(i, f) for i, f in missing.items() if i not in absent]
    for i, files in partial[:20]:
        lines.append(f"  demo {i:03d}: missing {', '.join(files)}")
    if len(partial) > 20:
        lines.append(f"  ... and {len(partial) - 20} more incomplete demos")
    if no_calib:
        lines.append(f"  calibration {Path(root) / CALIBRATION} missing")
    lines.append(fix_hint(task, condition, missing or ids, root))
    raise DemoDataError("\n".join(lines))


def read_json(path: Path, what: str):
    """Load a JSON file of a demo, turning absence or corruption into a DemoDataError."""
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise DemoDataError(f"{what} missing: {path} (layout: {LAYOUT_DOC})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise DemoDataError(f"{what} unreadable: {path}: {e}; rewrite or regenerate it") from e
