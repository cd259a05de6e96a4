"""A job's identity, in one place: run label, config hash, results root, horizon.

The session, the executors, the callbacks and the scripts import these names from here,
so the runner (a thin `run(cfg)`) and the session never import each other.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from hydra.utils import to_absolute_path
from omegaconf import DictConfig, OmegaConf

# Keys that never change a result: they are left out of the config hash. eval.rollouts only
# says how many rollouts to run (a short run is a prefix of a long one), so it is out too.
# How rollouts are spread over processes (serial, workers) never changes a record either
# (tested); the GPU simulation does, so `eval.executor=gpu` stays in (see `config_hash`).
HASH_EXCLUDED = (
    "eval.run", "eval.rollouts", "eval.progress_bar", "eval.executor", "eval.workers", "eval.save_videos",
    "eval.retry_errors", "eval.camera_render",
    "results_dir", "data.root", "demos.root", "bank.data_dir", "overwrite", "logger", "vlm",
    "benchmark_tasks", "policy.checkpoint", "policy.pretrained", "policy.model.checkpoint",
    "policy.model.pretrained", "checkpoints_dir", "policy.reuses",
    # Which sweep launched a job, and which training seed's checkpoint it reads (like
    # policy.checkpoint: the checkpoint's sha256 is in every record; seeds record apart).
    "sweep", "train_seed",
)
GPU_EXECUTORS = ("gpu",)
# A policy class renamed after records were made under its old name: hashed under that name, so a
# name that now says what it holds does not orphan the records (a rename changes no behaviour).
HASHED_AS = {"baselines.point_policy.policy.TrainedPointPolicy": "baselines.point_policy.policy.PointPolicyPolicy"}
# Where a policy reaches a server (a served checkpoint, the VLM of its instructions) and how
# patiently: another port or timeout never changes what is asked or answered (the answers are
# cached by model and prompt), so these keys are dropped wherever they sit inside `policy`.
ENDPOINT_KEYS = frozenset({"uri", "base_url", "api_key", "api_key_env", "timeout_s", "connect_timeout_s",
                           "max_retries", "config_hint"})


def without_endpoints(tree):
    """`tree` (plain containers) with every `ENDPOINT_KEYS` entry removed, at any depth."""
    if isinstance(tree, dict):
        return {k: without_endpoints(v) for k, v in tree.items() if k not in ENDPOINT_KEYS}
    if isinstance(tree, list):
        return [without_endpoints(v) for v in tree]
    return tree


def drop_dotted(tree: dict, dotted: str) -> None:
    """Remove the entry at `dotted` ("policy.model.checkpoint") from plain nested dicts, if present."""
    *parents, leaf = dotted.split(".")
    for key in parents:
        tree = tree.get(key) if isinstance(tree, dict) else None
        if not isinstance(tree, dict):
            return
    tree.pop(leaf, None)


def config_hash(cfg: DictConfig) -> str:
    """A short hash of the resolved config minus what does not change results.

    Paths are left out. The starting states are checked apart from this, record by
    record (`RecordLog`'s `same_start`), so that growing a bank leaves records valid. The
    horizon is hashed as it takes effect (the task's registered one when the config says
    null), and the simulation backend whenever it is the GPU's.
    """
    c = OmegaConf.to_container(cfg, resolve=True)
    c.pop("hydra", None)
    executor = (c.get("eval") or {}).get("executor", "serial")
    hashed_demo_pool(c)
    for dotted in HASH_EXCLUDED:
        drop_dotted(c, dotted)
    if "policy" in c:
        c["policy"] = without_endpoints(c["policy"])
        model = c["policy"].get("model")
        if isinstance(model, dict) and model.get("_target_") in HASHED_AS:
            model["_target_"] = HASHED_AS[model["_target_"]]
    if isinstance(c.get("task"), dict) and "id" in c["task"]:
        c["task"]["max_episode_steps"] = horizon(cfg)
    if executor in GPU_EXECUTORS:
        c["sim_backend"] = sim_backend(executor)
    if OmegaConf.select(cfg, "task.criterion", default="paper") == "strict":
        from roboreel.tasks.criteria import STRICT_VERSION

        c["strict_version"] = STRICT_VERSION  # its thresholds are code, not config
    return hashlib.sha256(json.dumps(c, sort_keys=True, default=str).encode()).hexdigest()[:16]


def hashed_demo_pool(c: dict) -> None:
    """Keep `eval.demo_pool` in the plain config `c` only where it chooses the videos shown: a shuffled
    run's pool, named or its checkpoint's, as a sorted set (the plan does not depend on its order).

    A null pool (the suite's tasks, `benchmark_tasks`, which is not hashed either, as before the key
    existed) and a paired or blank run's pool are left out, so every committed record keeps its hash.
    """
    e = c.get("eval")
    if not isinstance(e, dict) or "demo_pool" not in e:
        return
    pool = e.pop("demo_pool")
    if pool is not None and e.get("demo") == "shuffled":
        e["demo_pool"] = sorted({str(t) for t in pool})


def sim_backend(executor: str) -> str:
    """ManiSkill's simulation backend an executor runs on."""
    return "physx_cuda" if executor in GPU_EXECUTORS else "physx_cpu"


def horizon(cfg: DictConfig) -> int:
    """The episode horizon: `task.max_episode_steps` when set, else the task's registered one.

    The registration (`@register_task(..., max_episode_steps=...)`) is the one place a task
    states it; a config sets it only to shorten runs (tests, smoke checks).
    """
    from roboreel.tasks import TASKS

    registered = int(TASKS.get(cfg.task.id).MAX_EPISODE_STEPS)
    steps = cfg.task.get("max_episode_steps")
    if steps is None:
        return registered
    if int(steps) < 1:  # 0 would read as "unset" further down and run the registered horizon under a hash of 0
        raise ValueError(f"task.max_episode_steps={steps}: an episode needs at least 1 control step; leave it "
                         f"unset (null) for {cfg.task.id}'s registered horizon of {registered} steps")
    return int(steps)


# Words a label may carry after its suite (and PD's setting): how the run was judged and
# what video it showed. `ND-strict-shuffled` is its own table, never averaged with ND.
LABEL_MODIFIERS = ("strict", "shuffled", "blank")


def label_suffix(cfg: DictConfig) -> str:
    """`-strict` for the strict criterion, `-shuffled` / `-blank` for a demo ablation, else ''."""
    criterion = OmegaConf.select(cfg, "task.criterion", default="paper")
    demo = OmegaConf.select(cfg, "eval.demo", default="paired")
    return ("-strict" if criterion == "strict" else "") + ("" if demo == "paired" else f"-{demo}")


def run_label(cfg: DictConfig) -> str:
    """The label folder a run writes under: the suite label and its modifiers (`ND-strict`)."""
    return suite_label(cfg.suite) + label_suffix(cfg)


def suite_label(suite: DictConfig) -> str:
    """ND, WD, ED, or PD-clean / PD-distract for a suite with settings."""
    return f"{suite.name}-{suite.setting}" if suite.get("setting") else suite.name


def suite_distract(suite: DictConfig) -> bool:
    """Whether the suite evaluates in the distracted env (and so on the distracted bank)."""
    if suite.get("setting"):
        return bool(suite.settings[suite.setting])
    return bool(suite.distract)


def sweep_labels(cfg: DictConfig) -> list[str]:
    """Every label a multirun of this config can write (both settings for PD)."""
    suite, suffix = cfg.suite, label_suffix(cfg)
    if suite.get("settings"):
        return [f"{suite.name}-{s}{suffix}" for s in suite.settings]
    return [suite.name + suffix]


def results_root(cfg: DictConfig) -> Path:
    """The results folder as an absolute path (Hydra may have changed the working directory).

    Learned rows evaluated from another training seed than 0 (`train_seed=S`) record under
    `<results_dir>/seed<S>/`: each seed's tables stand alone, and `roboreel.results.training_seeds`
    puts them side by side.
    """
    from roboreel.sweeps import seed_dir

    seed = OmegaConf.select(cfg, "train_seed", default=0)
    return Path(to_absolute_path(str(cfg.results_dir) + seed_dir(seed)))


def record_path(results_dir: str | Path, label: str, policy: str, task: str, run: int) -> Path:
    """`<results_dir>/<suite label>/<policy>/<task>/run<K>.jsonl`."""
    return Path(results_dir) / label / policy / task / f"run{run}.jsonl"
