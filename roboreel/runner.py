"""One Hydra job = one evaluation run of one cell: set up, roll out, record.

`run(cfg)` instantiates the env, the bank, the policy and the demonstrations from the
composed config, executes the run's rollouts (skipping those already recorded), and
returns the run's success rate. Aggregation happens elsewhere (`roboreel.results`).
"""

from __future__ import annotations

import hashlib
import json
import logging
from pathlib import Path

from hydra.utils import to_absolute_path
from omegaconf import DictConfig, OmegaConf

log = logging.getLogger("roboreel")
# Keys that never change a result: they are left out of the config hash. eval.rollouts only
# says how many rollouts to run (a short run is a prefix of a long one), so it is out too.
HASH_EXCLUDED = ("eval.run", "eval.rollouts", "eval.progress_bar", "results_dir", "data.root", "demos.root",
                 "bank.data_dir", "overwrite", "logger", "workers", "annotator", "benchmark_tasks")


def config_hash(cfg: DictConfig) -> str:
    """A short hash of the resolved config minus what does not change results.

    Paths are left out. The starting states are checked apart from this, record by
    record (`RecordLog`'s `same_start`), so that growing a bank leaves records valid.
    """
    c = OmegaConf.to_container(cfg, resolve=True)
    c.pop("hydra", None)
    for dotted in HASH_EXCLUDED:
        node, *path = dotted.split(".")
        parent = c
        for key in [node, *path][:-1]:
            parent = parent.get(key, {}) if isinstance(parent, dict) else {}
        if isinstance(parent, dict):
            parent.pop(([node, *path])[-1], None)
    return hashlib.sha256(json.dumps(c, sort_keys=True, default=str).encode()).hexdigest()[:16]


def suite_label(suite: DictConfig) -> str:
    """ND, WD, ED, or PD-clean / PD-distract for a suite with settings."""
    return f"{suite.name}-{suite.setting}" if suite.get("setting") else suite.name


def suite_distract(suite: DictConfig) -> bool:
    """Whether the suite evaluates in the distracted env (and so on the distracted bank)."""
    if suite.get("setting"):
        return bool(suite.settings[suite.setting])
    return bool(suite.distract)


def run(cfg: DictConfig) -> float:
    """Run one evaluation run; returns its success rate in percent."""
    from roboreel.protocol.session import PolicyCannotAttempt, RunSession

    try:
        session = RunSession(cfg)
    except PolicyCannotAttempt as exc:  # an N/A cell: nothing to run, the table says N/A
        log.warning("skipped: %s", exc)
        return float("nan")
    try:
        return session.execute()
    finally:
        session.close()


def write_policy_meta(label_dir: Path, cfg: DictConfig) -> None:
    """`<label>/<policy>/policy.json`: what the aggregator needs to place the policy's row."""
    p = cfg.policy
    meta = dict(name=p.name, display_name=p.display_name, family=p.family, order=p.order,
                tasks=list(p.tasks) if p.tasks is not None else None)
    path = label_dir / p.name / "policy.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(meta, indent=2) + "\n")
    tmp.replace(path)


def results_root(cfg: DictConfig) -> Path:
    return Path(to_absolute_path(str(cfg.results_dir)))
