"""A LeRobot checkpoint on disk: its folder, its config, the export it was trained on, and what can go wrong.

`lerobot-train` writes ``<output_dir>/checkpoints/<step>/pretrained_model/`` holding
``config.json`` (the policy's type and features) and ``model.safetensors`` (the weights and the
normalisation statistics), beside ``train_config.json`` (the dataset root among it). A RoboReel
export (`python -m roboreel.collect export`) keeps, in ``meta/roboreel.json``, how its frames were
recorded: the robot, cameras, size and rate. That is the checkpoint's visual signature, which the
run reads before it builds the env, as it does for a checkpoint of ours (`roboreel.protocol.visuals`).
"""

from __future__ import annotations

import json
from pathlib import Path

from roboreel.collect.lerobot_export import SIDECAR
from roboreel.policies.base import ACTION_DIM
from roboreel.tasks.cameras import DEFAULT_CAMERAS
from roboreel.tasks.proprio import PROPRIO_DIM
from roboreel.training.episodes import CONTROL_MODE

CONFIG, WEIGHTS, TRAIN_CONFIG = "config.json", "model.safetensors", "train_config.json"
IMAGE_PREFIX = "observation.images."


class LeRobotCheckpointError(ValueError):
    """A LeRobot checkpoint that cannot be evaluated here; the message says what to do."""


def checkpoint_folder(pretrained) -> Path:
    """`policy.pretrained` as a ``pretrained_model`` folder, or the error naming the folder to give."""
    if pretrained is None:
        raise LeRobotCheckpointError("policy=lerobot needs policy.pretrained=<lerobot-train's "
                                     "output_dir>/checkpoints/<step>/pretrained_model")
    folder = Path(str(pretrained)).expanduser()
    if (folder / CONFIG).is_file() and (folder / WEIGHTS).is_file():
        return folder
    last = folder / "checkpoints" / "last" / "pretrained_model"
    hint = f"; it looks like a training run: policy.pretrained={last}" if (last / CONFIG).is_file() else ""
    raise LeRobotCheckpointError(f"{folder} is not a LeRobot checkpoint (no {CONFIG} and {WEIGHTS} in it): point "
                                 f"policy.pretrained at lerobot-train's <output_dir>/checkpoints/<step>/pretrained_model{hint}")


def read_config(folder: Path) -> dict:
    return json.loads((folder / CONFIG).read_text())


def policy_type(folder: Path) -> str:
    kind = read_config(folder).get("type")
    if not kind:
        raise LeRobotCheckpointError(f"{folder / CONFIG} names no policy type: is it a LeRobot policy config?")
    return str(kind)


# What LeRobot 0.3's classes fetch from the hub while they are built, whatever the checkpoint holds
# (its weights come from model.safetensors; these are the backbones' configs and tokenizers).
HUB_PARTS = {"smolvla": ("vlm_model_name", "HuggingFaceTB/SmolVLM2-500M-Video-Instruct"),
             "pi0": (None, "google/paligemma-3b-pt-224"),
             "pi0fast": (None, "google/paligemma-3b-pt-224 and physical-intelligence/fast")}


def hub_parts_error(folder: Path, config: dict, err: OSError) -> LeRobotCheckpointError:
    """The build of `config`'s class asked the hub for something the offline cache lacks."""
    field, default = HUB_PARTS.get(config.get("type"), (None, "the repos it names"))
    repos = config.get(field, default) if field else default
    return LeRobotCheckpointError(
        f"{folder}: LeRobot's {config.get('type')} builds parts of itself from the Hugging Face hub ({repos}: "
        f"configs and tokenizers), and nothing downloads here (HF_HUB_OFFLINE=1): put them in the local Hugging "
        f"Face cache first (`huggingface-cli download <repo>` where there is network, then copy "
        f"~/.cache/huggingface/hub, or point HF_HOME at a cache holding them). LeRobot said: {err}")


def export_meta(folder: Path, dataset_meta=None) -> dict:
    """The export's ``meta/roboreel.json``: from `dataset_meta` (the file, or the export's root), else found
    through the checkpoint's ``train_config.json`` (its dataset root)."""
    if dataset_meta is not None:
        path = Path(str(dataset_meta)).expanduser()
        path = path / SIDECAR if path.is_dir() else path
    else:
        train = folder / TRAIN_CONFIG
        root = (json.loads(train.read_text()).get("dataset") or {}).get("root") if train.is_file() else None
        path = Path(str(root)).expanduser() / SIDECAR if root else None
    if path is None or not path.is_file():
        raise LeRobotCheckpointError(
            f"cannot tell what the data of {folder} looked like: {path or 'no dataset root in ' + TRAIN_CONFIG} "
            f"is not a RoboReel export's {SIDECAR}. Give it: policy.model.dataset_meta=<the export's root>")
    return json.loads(path.read_text())


def visual_signature(meta: dict) -> dict:
    """What the policy saw in training (the export's recording), as our checkpoints' signature says it."""
    return dict(robot_uids=meta["robot_uids"], camera_size=[int(meta["width"]), int(meta["height"])],
                cameras=list(meta["cameras"]), control_freq=int(meta["fps"]), control_mode=CONTROL_MODE)


def cameras_read(config: dict) -> tuple[str, ...]:
    """The env cameras an input feature names (``observation.images.<cam>``), checked against the rig."""
    features = config.get("input_features") or {}
    cameras, problems = [], []
    for key, feature in features.items():
        shape = list(feature.get("shape") or [])
        if key.startswith(IMAGE_PREFIX):
            cam = key[len(IMAGE_PREFIX):]
            if cam in DEFAULT_CAMERAS:
                cameras.append(cam)
            else:
                problems.append(f"{key}: no camera {cam!r} in the rig ({', '.join(DEFAULT_CAMERAS)})")
        elif key == "observation.state":
            if shape != [PROPRIO_DIM]:
                problems.append(f"observation.state of shape {shape}: the env gives the {PROPRIO_DIM}-d proprio "
                                "(PROPRIO_LAYOUT, what `roboreel.collect export` writes)")
        else:
            problems.append(f"{key}: not an observation the env gives (observation.state, observation.images.<cam>)")
    action = (config.get("output_features") or {}).get("action") or {}
    if list(action.get("shape") or []) != [ACTION_DIM]:
        problems.append(f"action of shape {action.get('shape')}: the env takes {ACTION_DIM}-d absolute joint targets "
                        "(7 arm joints + gripper), what the export writes as `action`")
    if problems:
        raise LeRobotCheckpointError("this LeRobot policy cannot be evaluated here: " + "; ".join(problems))
    return tuple(cameras)


def display_name(pretrained) -> str:
    """The row's label from the checkpoint's type (``ACT (LeRobot)``); ``LeRobot`` where none is readable."""
    try:
        kind = policy_type(checkpoint_folder(pretrained))
    except (LeRobotCheckpointError, OSError, ValueError):
        return "LeRobot"
    names = {"act": "ACT", "diffusion": "Diffusion Policy", "smolvla": "SmolVLA", "pi0": "$\\pi_0$",
             "pi0fast": "$\\pi_0$-FAST", "vqbet": "VQ-BeT", "tdmpc": "TD-MPC"}
    return f"{names.get(kind, kind)} (LeRobot)"
