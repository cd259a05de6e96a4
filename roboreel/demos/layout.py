"""The on-disk layout of the RoboReel human demonstrations, as code: paths, `meta.json`,
splits, the reader's checks (`DemoDataError`). The layout itself (folders, files, fields,
calibration, keypoints, the atomic writer) is specified in one place, `roboreel/demos/LAYOUT.md`;
the paper's dataset and the simulator's stand-in set share it, so every reader works on either.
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
