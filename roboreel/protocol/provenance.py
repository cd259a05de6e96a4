"""The version stamps every record carries: what a run's numbers depend on, beside its config hash."""

from __future__ import annotations

import importlib.metadata

import roboreel
from roboreel.results.manifest import code_commit
from roboreel.tasks.criteria import STRICT_VERSION
from roboreel.tasks.distractors import DISTRACTOR_VERSION

# Libraries a learned policy's numbers depend on: their versions go into every record.
STACK = ("torch", "lerobot", "transformers")


def stack_versions() -> dict:
    out = {}
    for name in STACK:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def run_versions(bank, env, policy) -> dict:
    """A run's stamps: the code and simulator versions, the bank's and env's, the robot's visuals, the
    distractor and strict-criterion versions where they apply, and what identifies the policy's weights.

    Args:
        bank: the run's `EvaluationBank`; env: a sub-env's ManiSkill env (unwrapped); policy: the built policy.
    """
    import mani_skill
    import sapien

    return dict(roboreel=roboreel.__version__, code_commit=code_commit(), mani_skill=mani_skill.__version__,
                sapien=sapien.__version__, **stack_versions(), bank_sha256=bank.sha256, env_version=env.ENV_VERSION,
                robot_visuals="lowpoly" if env.robot_uids.endswith("lowpoly") else "original",
                **({"distractor_version": DISTRACTOR_VERSION} if bank.distract else {}),
                **({"strict_version": STRICT_VERSION} if env.criterion == "strict" else {}),
                **{f"policy_{k}": v for k, v in policy.provenance().items()})
