"""Every config node composes and instantiates; typos fail at composition."""

from __future__ import annotations

from pathlib import Path

import pytest
from hydra.errors import ConfigCompositionException, MissingConfigException
from hydra.utils import instantiate
from omegaconf.errors import ConfigKeyError

from roboreel.protocol.identity import horizon
from tests.conftest import REPO, run_py

POLICIES = sorted(p.stem for p in (REPO / "conf/policy").glob("*.yaml"))
SUITES = sorted(p.stem for p in (REPO / "conf/suite").glob("*.yaml"))
TASK_CONFIGS = sorted(p.stem for p in (REPO / "conf/task").glob("*.yaml"))
SWEEPS = sorted(p.stem for p in (REPO / "sweeps").glob("*.yaml"))


@pytest.mark.parametrize("policy", POLICIES)
def test_every_policy_instantiates_with_metadata(compose, policy):
    cfg = compose(f"policy={policy}")
    assert cfg.policy.name == policy
    from roboreel.results.metadata import FAMILIES

    assert cfg.policy.family in FAMILIES  # the results know its group (an unknown one only warns there)
    if cfg.policy.get("checkpoint") and (cfg.policy.get("backend") or "torch") == "torch":  # learned: weights train.py wrote
        from roboreel.config import build
        from roboreel.training import CheckpointError

        owner = Path(cfg.policy.checkpoint).relative_to(cfg.checkpoints_dir).parts[0]  # whose training writes it
        missing = compose(f"policy={policy}", "checkpoints_dir=/nonexistent")
        with pytest.raises(CheckpointError, match=f"python train.py policy={owner} suite=ND"):
            build(missing.policy.model)
        assert hasattr(build(cfg.policy.learner), "loss")
        return
    if policy == "lerobot":  # an external checkpoint, named at evaluation (tests/test_lerobot_policy.py)
        from baselines.lerobot.checkpoint import LeRobotCheckpointError
        from roboreel.config import build

        with pytest.raises(LeRobotCheckpointError, match=r"policy=lerobot needs policy.pretrained="):
            build(cfg.policy.model)  # the runner's build: the constructor's own error
        return
    model = instantiate(cfg.policy.model)
    assert hasattr(model, "act") and hasattr(model, "cameras")


def test_the_parent_knows_which_policies_watch_the_demo(compose):
    """A run renders its missing stand-in demos once, before any worker builds the policy, so it
    asks the config (`executors.watches_demo`); that must say what the built policy's `uses_demo`
    says. Found wrong: the expert SeeDo row rendered 20 WD demos it never reads (15 min here), and
    the video pi0.5 rows left them to each worker. Every row that builds without weights (pi0.5
    through its served back end, which connects only when asked)."""
    from roboreel.policies.base import as_batched
    from roboreel.protocol.executors import watches_demo

    watching = {}
    for policy in POLICIES:
        cfg = compose(f"policy={policy}")
        if cfg.policy.get("backend"):
            cfg = compose(f"policy={policy}", "policy.backend=openpi")
        elif cfg.policy.get("checkpoint") or policy == "lerobot":
            continue  # a learned row: building it needs its weights
        built = as_batched(instantiate(cfg.policy.model))
        assert watches_demo(cfg) == built.uses_demo, policy
        watching[policy] = built.uses_demo
        built.close()
    assert watching["seedo_expert"] is False and watching["seedo"] is True and watching["oracle"] is False
    assert watching["vid_pi05_uniform"] and watching["vlm_pi05"] and not watching["expert_pi05"]


def test_task_configs_match_registered_tasks(compose):
    from roboreel.tasks import TASKS

    assert TASK_CONFIGS == TASKS.names()
    for task in TASK_CONFIGS:
        cfg = compose(f"task={task}")
        cls = TASKS.get(task)
        assert cfg.task.max_episode_steps is None  # the registration states the horizon, once
        assert horizon(cfg) == cls.MAX_EPISODE_STEPS >= 2 * cfg.task.paper_oracle_steps
        assert horizon(compose(f"task={task}", "task.max_episode_steps=7")) == 7


@pytest.mark.parametrize("suite", SUITES)
def test_every_suite_sweeps_every_task_and_three_runs(compose, suite):
    from roboreel.tasks import TASKS

    cfg = compose(f"suite={suite}", hydra_config=True)
    params = cfg.hydra.sweeper.params
    assert sorted(params["task"].split(",")) == TASKS.names(), "update benchmark_tasks in conf/config.yaml"
    assert params["eval.run"] == "0,1,2"


@pytest.mark.parametrize("sweep", SWEEPS)
def test_every_sweep_composes(compose, sweep):
    cfg = compose(f"+sweep={sweep}", hydra_config=True)
    assert cfg.hydra.sweeper.params


def test_typo_in_eval_key_fails_at_composition(compose):
    with pytest.raises(ConfigCompositionException):
        compose("eval.rollout=3")


def test_wrong_type_fails_at_composition(compose):
    # The dataclass schema types every node: a value of the wrong type never composes.
    for bad in ("eval.rollouts=twenty", "suite.distract=maybe", "policy.order=first"):
        with pytest.raises(ConfigCompositionException):
            compose(bad)


@pytest.mark.parametrize("steps", [0, -5])
def test_a_horizon_under_one_step_is_refused_naming_the_registered_one(compose, steps):
    # 0 once read as "unset" in the env factory: the registered 280 steps ran under a config hash of 0.
    from roboreel.protocol.identity import horizon

    with pytest.raises(ValueError, match="at least 1 control step.*pick_cube's registered horizon of 280"):
        horizon(compose("task=pick_cube", f"task.max_episode_steps={steps}"))
    assert horizon(compose("task=pick_cube")) == 280 and horizon(compose("task=pick_cube", "task.max_episode_steps=7")) == 7


def test_schema_rejects_unknown_keys_in_group_files(tmp_path, compose):
    from omegaconf import OmegaConf

    from roboreel.config import PolicyConfig

    schema = OmegaConf.structured(PolicyConfig)
    with pytest.raises(ConfigKeyError):
        OmegaConf.merge(schema, {"name": "x", "famly": "implicit"})


def test_unknown_group_option_lists_valid_ones(compose):
    with pytest.raises(MissingConfigException) as err:
        compose("suite=XX")
    assert "ND" in str(err.value) and "WD" in str(err.value)


def test_cli_unknown_suite_prints_hydra_options():
    proc = run_py("suite=XX", timeout=120)
    assert proc.returncode != 0
    assert "Could not find 'suite/XX'" in proc.stderr and "ND" in proc.stderr


def test_cli_help_and_cfg_job():
    proc = run_py("--help", timeout=120)
    assert proc.returncode == 0 and "suite: ED, ND, PD, WD" in proc.stdout
    proc = run_py("--cfg", "job", "task=pick_cube", "eval.run=2", timeout=120)
    assert proc.returncode == 0 and "run: 2" in proc.stdout


def test_make_exports_hf_hub_offline_as_huggingface_reads_it():
    """`make run` / `make test` are offline for huggingface_hub: the exported value is exactly "1"
    (a comment after it on the same line would keep the spaces before it, which it reads as false)."""
    import shutil
    import subprocess

    if shutil.which("make") is None:
        pytest.skip("no make here")
    shown = subprocess.run(["make", "-s", "--no-print-directory", "--eval",
                            'print-offline: ; @printf "%s" "$$HF_HUB_OFFLINE"', "print-offline"],
                           cwd=REPO, capture_output=True, text=True, check=True).stdout
    assert shown == "1"
