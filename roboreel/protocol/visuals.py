"""What a run renders and shows, settled before anything reads the config: camera and stand-in
demo sizes, and the tasks a shuffled run takes its videos from.

A learned policy is evaluated under the visuals of the data it was trained on, and its
checkpoint says what they were (its ``signature``: `roboreel.training.data.visual_signature`
and `demo_signature`). So the config leaves them null, and null means "the checkpoint's":

| key (null)                                | the checkpoint's               | without one           |
|-------------------------------------------|--------------------------------|-----------------------|
| `env.camera_width`, `env.camera_height`   | `camera_size` (its robot data) | `DEFAULT_CAMERA_SIZE` |
| `demos.synth.width`, `demos.synth.height` | `demo_size` (its human videos) | `STAND_IN_SIZE`       |
| `demos.synth.cameras`                     | `demo_cameras`                 | the rig's `CAMERAS`   |
| `eval.demo_pool` (a shuffled run's)       | `tasks`, where it names two+   | stays null: the suite's tasks (`benchmark_tasks`) |

`resolve_visuals` writes the numbers into the config at the start of a run, so the config
hash, the records, the stand-in demos and the worker processes see values, never null: a run
that leaves them unset hashes as one that names the same values, and the defaults are the
values the config held before they could be null (every committed record keeps its hash). A
size named that differs from the checkpoint's is kept, and refused when the policy is set up
(`roboreel.policies.learned.check_visuals`). A checkpoint that is missing is left to the run's
preflight, which names its train command; an older one without `demo_size` gets the defaults.

The pool: a video of a task the policy never saw measures nothing, so a policy trained on
several tasks is shown the others of those. A pool named (`eval.demo_pool=[pick_cube,push_cube]`)
is kept. The pool is hashed only where it is a list (`identity.config_hash`): a null one shows what
it showed before the key existed, and hashes as it did.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig, OmegaConf, open_dict


def checkpoint_file(cfg: DictConfig) -> Path | None:
    """The checkpoint file the policy evaluates, where there is one to read (else None)."""
    path = OmegaConf.select(cfg, "policy.model.checkpoint", default=None)
    if path is None or not Path(str(path)).expanduser().is_file():
        return None
    return Path(str(path)).expanduser()


def checkpoint_signature(cfg: DictConfig) -> dict:
    """The visual signature of the checkpoint the policy evaluates, or {} (no checkpoint, or none there).
    A policy class whose weights are not our checkpoint says it itself (`visual_signature(model)`: a
    LeRobot checkpoint's is its training export's)."""
    from roboreel.protocol.executors import policy_class_attr

    own = policy_class_attr(cfg, "visual_signature", None)
    if callable(own):
        return own(cfg.policy.model) or {}
    path = checkpoint_file(cfg)
    if path is None:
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


def resolve_demo_pool(cfg: DictConfig) -> DictConfig:
    """Fill a shuffled run's null `eval.demo_pool` with its checkpoint's training tasks where it names
    two or more (in place; a pool named is kept); returns `cfg`. Else the pool stays null: the suite's."""
    e = cfg.get("eval")
    if e is None or e.get("demo") != "shuffled" or e.get("demo_pool") is not None:
        return cfg
    path = checkpoint_file(cfg)
    if path is None:
        return cfg
    from roboreel.training.checkpoint import read_trained_tasks

    trained = sorted(set(read_trained_tasks(path) or ()))
    if len(trained) >= 2:
        with open_dict(e):
            e.demo_pool = trained
    return cfg


def demo_pool(cfg: DictConfig) -> list[str]:
    """The tasks a shuffled run takes its videos from: `eval.demo_pool` (named, or the checkpoint's once
    `resolve_demo_pool` ran), else the suite's (`benchmark_tasks`).

    Raises:
        ValueError: the pool names a task that is not registered.
    """
    from roboreel.tasks import TASKS

    pool = OmegaConf.select(cfg, "eval.demo_pool", default=None)
    if pool is None:
        return str(cfg.benchmark_tasks).split(",")
    tasks = [str(t) for t in pool]
    unknown = [t for t in tasks if t not in TASKS]
    if unknown:
        raise ValueError(f"eval.demo_pool names unknown tasks {unknown}; known: {', '.join(TASKS.names())} "
                         "(e.g. eval.demo_pool=[pick_cube,push_cube], or null for the checkpoint's training tasks)")
    return tasks
