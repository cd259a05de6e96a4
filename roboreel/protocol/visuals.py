"""What a run renders, settled before anything reads the config: camera and stand-in demo sizes.

A learned policy is evaluated under the visuals of the data it was trained on, and its
checkpoint says what they were (its ``signature``: `roboreel.training.data.visual_signature`
and `demo_signature`). So the config leaves them null, and null means "the checkpoint's":

| key (null)                                | the checkpoint's               | without one           |
|-------------------------------------------|--------------------------------|-----------------------|
| `env.camera_width`, `env.camera_height`   | `camera_size` (its robot data) | `DEFAULT_CAMERA_SIZE` |
| `demos.synth.width`, `demos.synth.height` | `demo_size` (its human videos) | `STAND_IN_SIZE`       |
| `demos.synth.cameras`                     | `demo_cameras`                 | the rig's `CAMERAS`   |

`resolve_visuals` writes the numbers into the config at the start of a run, so the config
hash, the records, the stand-in demos and the worker processes see values, never null: a run
that leaves them unset hashes as one that names the same values, and the defaults are the
values the config held before they could be null (every committed record keeps its hash). A
size named that differs from the checkpoint's is kept, and refused when the policy is set up
(`roboreel.policies.learned.check_visuals`). A checkpoint that is missing is left to the run's
preflight, which names its train command; an older one without `demo_size` gets the defaults.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig, OmegaConf, open_dict


def checkpoint_signature(cfg: DictConfig) -> dict:
    """The visual signature of the checkpoint the policy evaluates, or {} (no checkpoint, or none there)."""
    path = OmegaConf.select(cfg, "policy.model.checkpoint", default=None)
    if path is None or not Path(str(path)).expanduser().is_file():
        return {}  # torch is imported only for a checkpoint that is there to read
    from roboreel.training.checkpoint import read_signature

    return read_signature(path) or {}


def resolve_visuals(cfg: DictConfig) -> DictConfig:
    """Fill the null camera and stand-in demo sizes of `cfg` in place (see the module table); returns it."""
    from roboreel.demos.layout import CAMERAS
    from roboreel.demos.synth import STAND_IN_SIZE
    from roboreel.tasks.cameras import DEFAULT_CAMERA_SIZE

    signature = checkpoint_signature(cfg)
    width, height = signature.get("camera_size") or DEFAULT_CAMERA_SIZE
    fill(cfg.get("env"), camera_width=int(width), camera_height=int(height))
    demo_width, demo_height = signature.get("demo_size") or STAND_IN_SIZE
    cameras = [str(c) for c in signature.get("demo_cameras") or CAMERAS]
    fill(OmegaConf.select(cfg, "demos.synth", default=None), width=int(demo_width), height=int(demo_height),
         cameras=cameras)
    return cfg


def fill(node: DictConfig | None, **values) -> None:
    """Set each key of `node` that is null or absent to its value (a named one is kept)."""
    if node is None:
        return
    with open_dict(node):
        for key, value in values.items():
            if node.get(key) is None:
                node[key] = value
