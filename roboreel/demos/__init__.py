"""RoboReel human demonstrations: the on-disk layout, reading, writing, frame selection.

* `layout`: the documented layout (also in LAYOUT.md), splits, `check_dataset`.
* `DemoWriter`: writes one demo atomically (used by the stand-in generator).
* `DemoDataset` / `Demo`: read demos; frames are decoded on request.
* `uniform_indices` / `keyframe_indices`: which frames a video policy sees.
* Keyframes from a VLM: `roboreel.vlm.KeyframeAnnotator` (the one VLM client).

Command line: ``python -m roboreel.demos {check,synth} ...``.
"""

from roboreel.demos.dataset import Demo, DemoDataset, Keypoints, load_calibration
from roboreel.demos.frames import (
    keyframe_distance,
    keyframe_indices,
    keyframe_weights,
    uniform_indices,
)
from roboreel.demos.layout import (
    CAMERAS,
    CONDITIONS,
    FPS,
    SPLIT,
    DemoDataError,
    check_dataset,
    demo_dir,
    format_ids,
    parse_ids,
    split_ids,
)
from roboreel.demos.writer import DemoWriter, write_calibration

__all__ = [
    "CAMERAS",
    "CONDITIONS",
    "FPS",
    "SPLIT",
    "Demo",
    "DemoDataError",
    "DemoDataset",
    "DemoWriter",
    "Keypoints",
    "check_dataset",
    "demo_dir",
    "format_ids",
    "keyframe_distance",
    "keyframe_indices",
    "keyframe_weights",
    "load_calibration",
    "parse_ids",
    "split_ids",
    "uniform_indices",
    "write_calibration",
]
