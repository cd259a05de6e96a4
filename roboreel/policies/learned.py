"""What every learned policy does at evaluation: load its checkpoint, check its eyes.

A checkpoint records what its training data looked like (`roboreel.training.data.
visual_signature`: robot visuals, cameras, image size, control mode and frequency). A
policy evaluated under anything else would see another world than it learned in, so
`check_visuals` refuses it, naming each difference, unless ``policy.allow_visual_mismatch
=true``: then the differences go into every record (`provenance`) and the table footnote.
"""

from __future__ import annotations

from pathlib import Path

from roboreel.policies.base import EnvSpec, Policy
from roboreel.training import checkpoint as ckpt_io


class VisualMismatchError(ValueError):
    """The evaluation env renders what the policy's training data did not show."""


def visual_differences(signature: dict, spec: EnvSpec) -> list[str]:
    """Where the evaluation env (`spec`) differs from the training data (`signature`)."""
    out = []
    if spec.robot_uids and signature["robot_uids"] != spec.robot_uids:
        out.append(f"robot visuals: trained on {signature['robot_uids']}, evaluated on {spec.robot_uids} "
                   "(env.robot_visuals=auto picks the low-poly robot without CUDA, the full meshes with it)")
    if list(signature["camera_size"]) != list(spec.image_size):
        out.append(f"camera size: trained at {signature['camera_size']}, evaluated at {list(spec.image_size)} "
                   "(leave env.camera_width / env.camera_height unset: a run evaluates at the checkpoint's)")
    missing = [c for c in spec.cameras if c not in signature["cameras"]]
    if missing:
        out.append(f"cameras {missing} were not in the training data ({signature['cameras']})")
    if int(signature["control_freq"]) != int(spec.control_freq):
        out.append(f"control frequency: trained at {signature['control_freq']} Hz, evaluated at {spec.control_freq} Hz")
    return out


def check_visuals(signature: dict, spec: EnvSpec, allow: bool, checkpoint: str | Path) -> list[str]:
    """The differences (empty when none); raises `VisualMismatchError` unless `allow`."""
    diffs = visual_differences(signature, spec)
    if diffs and not allow:
        raise VisualMismatchError(f"{checkpoint} was trained under other visuals than this evaluation: "
                                  + "; ".join(diffs) + ". Evaluate where it was trained, or set "
                                  "policy.allow_visual_mismatch=true (the records and the table say so)")
    return diffs


def checkpoint_provenance(ckpt: dict, mismatch: list[str]) -> dict:
    """What the records say of a learned policy's weights (`Policy.provenance`)."""
    out = dict(checkpoint_sha256=ckpt["sha256"], checkpoint_step=int(ckpt["step"]), preset=ckpt.get("preset"),
               weights=ckpt.get("weights", "random init"), data_fingerprint=ckpt["data_fingerprint"])
    if mismatch:
        out["visual_mismatch"] = "; ".join(mismatch)
    return out


def train_command(policy: str, condition: str) -> str:
    """The command that writes `policy`'s checkpoint for a training condition (ND or WD, a suite name)."""
    return f"python train.py policy={policy} suite={condition}"


class TrainedPolicy(Policy):
    """A policy built from a `train.py` checkpoint (its config's ``model.checkpoint``).

    A missing one is found from the config (`preflight`) before the run renders its demos
    (minutes, the first time a suite runs) or builds an env, and named with its train command.
    """

    train_suffix = ""  # what the train command adds to `train_command` (PointPolicy: its task)

    @classmethod
    def train_command(cls, name: str, condition: str) -> str:
        return train_command(name, condition) + cls.train_suffix

    @classmethod
    def preflight(cls, model) -> None:
        ckpt_io.require(model.checkpoint, cls.train_command(model.name, model.condition))

    @classmethod
    def load_checkpoint(cls, path: str, name: str, condition: str) -> dict:
        return ckpt_io.load(path, cls.train_command(name, condition))
