"""Contact sheet of stand-in demos: one per task, front view, frames with keyframes marked.

Each row is one demo: six frames spread over it, keyframes (ground-truth events) framed
in red with their event name. Demos missing under the root are generated first.

    python scripts/demo_sheet.py [--root ~/.cache/roboreel/data/human] [--condition ND] [--out docs/demos.png]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")
FRAMES_PER_ROW = 6


def _frame_choice(demo) -> list[int]:
    """Keyframes first (spread), topped up with uniform frames, sorted."""
    from roboreel.demos.frames import keyframe_indices

    keys = [k for k in (demo.keyframes or []) if 0 < k < demo.num_frames - 1]
    return sorted(keyframe_indices(demo.num_frames, FRAMES_PER_ROW, keys, seed=0).tolist())


def _annotate(img: np.ndarray, index: int, event: str | None) -> np.ndarray:
    import cv2

    img = np.ascontiguousarray(img)
    if event:
        cv2.rectangle(img, (1, 1), (img.shape[1] - 2, img.shape[0] - 2), (255, 0, 0), 3)
    label = f"{index}" + (f" {event}" if event else "")
    cv2.putText(img, label, (5, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv2.LINE_AA)
    return img


def demo_row(demo) -> np.ndarray:
    events = {}
    for e in (demo.keyframes_doc or {}).get("events", []):
        events.setdefault(e["frame"], e["event"])
    idx = _frame_choice(demo)
    frames = demo.frames("front", idx)
    tiles = [_annotate(f, i, events.get(i)) for f, i in zip(frames, idx, strict=True)]
    return np.concatenate(tiles, axis=1)


def main() -> None:
    import imageio.v3 as iio

    from roboreel.demos.dataset import DemoDataset
    from roboreel.protocol.demos import eval_demos
    from roboreel.tasks import TASKS

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, default=Path("~/.cache/roboreel/data/human").expanduser())
    ap.add_argument("--condition", default="ND")
    ap.add_argument("--tasks", nargs="*", default=TASKS.names())
    ap.add_argument("--out", type=Path, default=Path("docs/demos.png"))
    args = ap.parse_args()
    rows = []
    for task in args.tasks:
        eval_demos(task, args.condition, str(args.root), generate_missing=True).prepare([80])
        demo = DemoDataset(args.root, task, args.condition, split=[80])[80]
        rows.append(demo_row(demo))
    width = max(r.shape[1] for r in rows)
    rows = [np.pad(r, ((0, 0), (0, width - r.shape[1]), (0, 0))) for r in rows]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(args.out, np.concatenate(rows, axis=0))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
