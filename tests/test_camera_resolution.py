"""A run's camera and stand-in demo sizes come from the policy's checkpoint (`roboreel.protocol.visuals`)."""

from __future__ import annotations

import pytest
import torch

import roboreel
from roboreel.config import build
from roboreel.demos.layout import CAMERAS
from roboreel.policies.learned import VisualMismatchError
from roboreel.protocol.identity import config_hash
from roboreel.protocol.session import RunSession
from roboreel.protocol.visuals import resolve_visuals
from roboreel.protocol.worker import RolloutWorker
from roboreel.training import CheckpointError
from roboreel.training.checkpoint import read_signature

AT64 = ("env.camera_width=64", "env.camera_height=64", "demos.synth.width=64", "demos.synth.height=64",
        "demos.synth.cameras=[front]")
AT_DEFAULTS = ("env.camera_width=224", "env.camera_height=224", "demos.synth.width=128", "demos.synth.height=128",
               f"demos.synth.cameras=[{','.join(CAMERAS)}]")
SHORT = ("eval.rollouts=1", "eval.run=0", "task.max_episode_steps=2", "eval.progress_bar=false")


def tiny_run(tiny_vid2robot, results, *extra: str) -> tuple[str, ...]:
    """run.py overrides of a one-rollout run of the tiny Vid2Robot, with no camera or demo size named."""
    root, ckpts, _ = tiny_vid2robot
    return ("suite=ND", "task=pick_cube", "policy=vid2robot_tiny", f"checkpoints_dir={ckpts}", f"data.root={root}",
            f"results_dir={results}", *SHORT, *extra)


def test_the_checkpoint_records_the_size_and_cameras_of_its_videos(tiny_vid2robot):
    _, ckpts, _ = tiny_vid2robot
    signature = read_signature(ckpts / "vid2robot_tiny/ND/last.pt")
    assert signature["camera_size"] == [64, 64] and signature["cameras"] == ["front", "hand"]
    assert signature["demo_size"] == [64, 64] and signature["demo_cameras"] == ["front"]


def test_a_checkpoint_evaluates_at_its_size_and_hashes_as_the_size_named(tiny_vid2robot, compose, tmp_path):
    """No size named: the run's env renders at the checkpoint's 64x64 (the policy sets up there, which
    it refuses at any other size), its stand-ins would be its videos' 64x64 front camera, and its
    records carry the hash of the run that named those sizes."""
    cfg = compose(*tiny_run(tiny_vid2robot, tmp_path))
    assert cfg.env.camera_width is None and cfg.demos.synth.width is None
    session = RunSession(cfg)
    try:
        worker = RolloutWorker(session.cfg, session.template)  # what every executor builds from the session's cfg
        worker.close()
    finally:
        session.close()
    assert worker.spec.image_size == (64, 64) and worker.spec.cameras == ("front", "hand")
    assert dict(cfg.demos.synth) == dict(width=64, height=64, cameras=["front"], depth=True)
    assert build(cfg.demos, task="pick_cube", condition="ND").synth == dict(cfg.demos.synth)  # what a stand-in gets
    assert session.records.config_hash == config_hash(compose(*tiny_run(tiny_vid2robot, tmp_path, *AT64)))


def test_a_size_named_that_differs_from_the_checkpoints_is_refused(tiny_vid2robot, compose, tmp_path):
    cfg = compose(*tiny_run(tiny_vid2robot, tmp_path, "env.camera_width=224", "env.camera_height=224"))
    with pytest.raises(VisualMismatchError, match=r"trained at \[64, 64\], evaluated at \[224, 224\] \(leave "
                                                  r"env.camera_width / env.camera_height unset"):
        roboreel.run(cfg)


def test_without_a_checkpoint_the_sizes_and_the_hash_are_the_old_defaults(compose):
    """A policy without weights (and so every committed reference row) hashes as it did when the
    config said 224 and 128x128 from every camera."""
    for policy in ("random", "oracle", "seedo"):
        cfg = resolve_visuals(compose(f"policy={policy}"))
        assert (cfg.env.camera_width, cfg.env.camera_height) == (224, 224)
        assert dict(cfg.demos.synth) == dict(width=128, height=128, cameras=list(CAMERAS), depth=True)
        assert config_hash(cfg) == config_hash(compose(f"policy={policy}", *AT_DEFAULTS))
    named = resolve_visuals(compose("policy=random", "env.camera_width=64", "demos.synth.width=32"))
    assert (named.env.camera_width, named.env.camera_height, named.demos.synth.width) == (64, 224, 32)


def test_a_missing_checkpoint_is_left_to_the_preflight(compose, tmp_path):
    cfg = compose("suite=ND", "task=pick_cube", "policy=vid2robot_tiny", f"checkpoints_dir={tmp_path}/none",
                  f"results_dir={tmp_path}", *SHORT)
    with pytest.raises(CheckpointError, match="python train.py policy=vid2robot_tiny suite=ND"):
        roboreel.run(cfg)
    assert cfg.env.camera_width == 224


def test_a_checkpoint_older_than_its_demo_size_renders_stand_ins_at_the_defaults(compose, tmp_path):
    signature = dict(robot_uids="roboreel_panda_lowpoly", camera_size=[96, 64], cameras=["front"], control_freq=30,
                     control_mode="pd_joint_pos")
    torch.save(dict(model={}, step=0, signature=signature), tmp_path / "old.pt")
    cfg = resolve_visuals(compose("policy=vid2robot_tiny", f"policy.checkpoint={tmp_path}/old.pt"))
    assert (cfg.env.camera_width, cfg.env.camera_height) == (96, 64)
    assert dict(cfg.demos.synth) == dict(width=128, height=128, cameras=list(CAMERAS), depth=True)
    (tmp_path / "torn.pt").write_bytes(b"not a checkpoint")
    assert read_signature(tmp_path / "torn.pt") is None and read_signature(tmp_path / "none.pt") is None
