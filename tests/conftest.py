"""Shared fixtures: a quiet, unattended simulator and composed configs."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp/roboreel-xdg")
os.makedirs(os.environ["XDG_RUNTIME_DIR"], exist_ok=True)
os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")


def _composer(config_name: str):
    """A function composing conf/<config_name>.yaml with overrides, as run.py / train.py would."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from roboreel.config import register_configs

    register_configs()

    def _compose(*overrides: str, hydra_config: bool = False):
        GlobalHydra.instance().clear()
        with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
            return hydra_compose(config_name, overrides=list(overrides), return_hydra_config=hydra_config)

    return _compose


@pytest.fixture
def compose():
    """Compose the real config (conf/config.yaml) with overrides, as `run.py` would."""
    from hydra.core.global_hydra import GlobalHydra

    yield _composer("config")
    GlobalHydra.instance().clear()


def run_py(*args: str, cwd: Path = REPO, timeout: int = 600, env: dict | None = None):
    """Run `python run.py ...` in a subprocess; returns the CompletedProcess."""
    import subprocess
    import sys

    full_env = {**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}
    return subprocess.run([sys.executable, str(REPO / "run.py"), *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=full_env)


@pytest.fixture(scope="session")
def standin_data(tmp_path_factory):
    """A tiny training set, built once a session: 2 pick_cube ND robot trajectories (front and
    hand at 64x64, with depth) and human videos 0-1 (train) and 80-81 (eval) at 64x64, front
    camera only, with depth (UniSkill's encoder reads RGB-D)."""
    from roboreel.collect import collect
    from roboreel.demos.synth import synthesize

    root = tmp_path_factory.mktemp("standin")
    collect("pick_cube", n=2, width=64, height=64, cameras=("front", "hand"),
            out=root / "robot" / "pick_cube" / "ND", log=None, depth=True)
    synthesize(root / "human", "pick_cube", "ND", [0, 1, 80, 81], width=64, height=64, cameras=("front",),
               depth=True, log=None)
    return root


def train_overrides(root, checkpoints, *extra: str, policy: str = "vid2robot_tiny") -> list[str]:
    """train.py overrides for a tiny learned policy on `standin_data`."""
    return [f"policy={policy}", "suite=ND", "train.tasks=[pick_cube]", "train.demo_ids=[0,1]",
            f"data.root={root}", f"checkpoints_dir={checkpoints}", "logger=none", "train.threads=1", *extra]


def eval_overrides(root, checkpoints, results, *extra: str, policy: str = "vid2robot_tiny") -> list[str]:
    """run.py overrides evaluating that policy where its data was recorded (64x64 cameras)."""
    return ["suite=ND", "task=pick_cube", f"policy={policy}", f"checkpoints_dir={checkpoints}",
            f"data.root={root}", "env.camera_width=64", "env.camera_height=64", "demos.synth.width=64",
            "demos.synth.height=64", "demos.synth.cameras=[front]", "demos.synth.depth=true",
            f"results_dir={results}", "eval.progress_bar=false", *extra]


@pytest.fixture(scope="session")
def compose_train():
    """Compose conf/train.yaml (what train.py runs) with overrides."""
    return _composer("train")


def _tiny(policy, steps, standin_data, compose_train, tmp_path_factory):
    from roboreel.training.loop import Trainer

    ckpts = tmp_path_factory.mktemp(f"checkpoints-{policy}")
    trainer = Trainer(compose_train(*train_overrides(standin_data, ckpts, f"train.steps={steps}",
                                                      "train.checkpoint_every=10", policy=policy)))
    trainer.run()
    return standin_data, ckpts, trainer


# Steps of each tiny preset's shared run (a checkpoint every 10); the kill-and-resume test
# replays it. UniSkill's step costs ~25x Vid2Robot's (its ResNet-18), hence fewer.
TINY_STEPS = {"vid2robot_tiny": 30, "uniskill_tiny": 12}


@pytest.fixture(scope="session")
def tiny_vid2robot(standin_data, compose_train, tmp_path_factory):
    """The tiny Vid2Robot trained 30 steps on `standin_data`: (data root, checkpoints dir, trainer)."""
    return _tiny("vid2robot_tiny", TINY_STEPS["vid2robot_tiny"], standin_data, compose_train, tmp_path_factory)


@pytest.fixture(scope="session")
def tiny_uniskill(standin_data, compose_train, tmp_path_factory):
    """The tiny UniSkill trained 12 steps on `standin_data`: (data root, checkpoints dir, trainer)."""
    return _tiny("uniskill_tiny", TINY_STEPS["uniskill_tiny"], standin_data, compose_train, tmp_path_factory)


@pytest.fixture(params=["vid2robot_tiny", "uniskill_tiny"])
def tiny_learned(request):
    """Each tiny learned baseline, trained once a session: (policy name, root, checkpoints, trainer)."""
    fixture = {"vid2robot_tiny": "tiny_vid2robot", "uniskill_tiny": "tiny_uniskill"}[request.param]
    return (request.param, *request.getfixturevalue(fixture))


def sub_env0_outcomes(cfg, root):
    """Sub-env 0's outcome (bank entry 0, training video 0) batched beside sub-env 1 shown video 1,
    then beside sub-env 1 shown video 80: equal outcomes mean a policy keeps its state per sub-env."""
    from roboreel.config import build
    from roboreel.demos.dataset import DemoDataset
    from roboreel.policies.base import Episode
    from roboreel.protocol.cell import RolloutSpec
    from roboreel.protocol.rollout import RolloutLoop
    from roboreel.protocol.simenvs import CPUEnvs, build_env

    cams = ("front", "hand")
    envs = CPUEnvs([build_env(cfg, cams), build_env(cfg, cams)], cams)
    bank = build(cfg.bank, task="pick_cube", distract=False)
    demos = DemoDataset(root / "human", "pick_cube", "ND", split=[0, 1, 80])
    specs = [RolloutSpec(0, 0, 0, None), RolloutSpec(0, 1, 1, None)]

    def sub_env0(other_demo: int):
        policy = build(cfg.policy.model)
        spec = envs.spec("pick_cube", 12)
        policy.setup(spec)

        def episode(s, i):
            return Episode(task="pick_cube", description="", demo=demos[0 if s.rollout == 0 else other_demo],
                           action_space=spec.action_space(), seed=bank.entry(s.bank_entry).seed)

        return dict(RolloutLoop(envs, policy, bank.entry, episode).run(specs))[specs[0]]

    try:
        return sub_env0(1), sub_env0(80)
    finally:
        envs.close()
