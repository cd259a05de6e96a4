"""The paper's tables as sweeps (`sweeps/<name>.yaml`, `python run.py -m +sweep=<name>`).

A sweep names its table's rows (`sweep.rows`, the paper's, in its order) and the
reference rows under them (`sweep.references`); its suite sets the tasks and runs. The
`roboreel.sweep_policies` resolver turns both lists into Hydra's comma list when the
sweeper reads its parameters, so a row whose policy has no config yet fails at
composition, listing the policies that exist.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from omegaconf import OmegaConf


class UnknownRowError(ValueError):
    """A sweep names a policy that has no config."""


def known_policies(conf_dirs: Sequence[Path] | None = None) -> list[str]:
    """The policies with a config (`conf/policy/<name>.yaml`)."""
    from roboreel.results.metadata import default_conf_dirs

    dirs = conf_dirs or default_conf_dirs()
    return sorted({p.stem for d in dirs for p in (Path(d) / "policy").glob("*.yaml")})


def trainable_policies() -> list[str]:
    """The policies whose composed config has a learner (what train.py trains). Composes every
    policy config, so it is asked only to name them in an error (or by the tests); outside a Hydra
    app, `roboreel.config.register_configs()` must have run."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from roboreel.results.metadata import default_conf_dirs

    def learned() -> list[str]:
        return [n for n in known_policies() if compose("train", overrides=[f"policy={n}"]).policy.get("learner")]

    if GlobalHydra.instance().is_initialized():  # inside train.py's Hydra app
        return learned()
    with initialize_config_dir(config_dir=str(default_conf_dirs()[0]), version_base="1.3"):
        return learned()


def sweep_policies(rows: Sequence[str], references: Sequence[str] | None = None) -> str:
    """`rows` then `references` as a comma list, every name checked against the policy configs.

    Raises:
        UnknownRowError: a name without `conf/policy/<name>.yaml`, with the list of those that exist.
    """
    names = [str(n) for n in (*rows, *(references or ()))]
    known = known_policies()
    missing = [n for n in names if n not in known]
    if missing:
        raise UnknownRowError(f"the sweep names {', '.join(missing)}, which {'has' if len(missing) == 1 else 'have'} "
                              f"no conf/policy/<name>.yaml (not built yet); policies that exist: {', '.join(known)}. "
                              "Add the policy (a file and a YAML), or drop the row with sweep.rows=[...]")
    if len(set(names)) != len(names):
        raise UnknownRowError(f"the sweep names a policy twice: {names}")
    return ",".join(names)


def seed_dir(seed: int | str | None) -> str:
    """The folder suffix of a training seed: '' for seed 0 (the one run the paper trains), else `/seed<S>`.

    Checkpoints (`<policy>/<condition>/seed<S>/last.pt`) and results (`<results_dir>/seed<S>/`)
    of other seeds sit beside the default run's, so a seed sweep never mixes with it.
    """
    return "" if seed is None or int(seed) == 0 else f"/seed{int(seed)}"


def lerobot_name(pretrained) -> str:
    """A LeRobot row's label from its checkpoint's type (`conf/policy/lerobot.yaml`'s display_name)."""
    from baselines.lerobot.checkpoint import display_name

    return display_name(pretrained)


def register_resolvers() -> None:
    """Register `roboreel.sweep_policies`, `roboreel.seed_dir` and `roboreel.lerobot_name` (idempotent)."""
    for name, fn in (("roboreel.sweep_policies", sweep_policies), ("roboreel.seed_dir", seed_dir),
                     ("roboreel.lerobot_name", lerobot_name)):
        if not OmegaConf.has_resolver(name):
            OmegaConf.register_new_resolver(name, fn)


__all__ = ["UnknownRowError", "known_policies", "trainable_policies", "register_resolvers", "seed_dir", "sweep_policies"]
