"""PointPolicy's geometry: the rigid fit recovers a pose from points; reflections are refused."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from baselines.point_policy.geometry import (
    NUM_POINTS,
    gripper_points,
    opening_of,
    points_in_world,
    rigid_fit,
    tcp_target,
)


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("opening", [0.0, 0.03, 0.08])
def test_the_fit_recovers_a_known_pose_below_a_millimetre(seed, opening):
    rng = np.random.default_rng(seed)
    rot = Rotation.random(random_state=seed).as_matrix()
    t = rng.uniform(-0.5, 0.5, 3)
    fit, found = tcp_target(points_in_world(rot, t, opening))
    assert gripper_points(opening).shape == (NUM_POINTS, 3)
    assert not fit.reflected and fit.rms < 1e-9 and found == pytest.approx(opening, abs=1e-9)
    moved = points_in_world(fit.rotation, fit.translation, found) - points_in_world(rot, t, opening)
    assert np.linalg.norm(moved, axis=1).max() < 1e-3
    assert np.linalg.norm(fit.translation - t) < 1e-3 and np.allclose(fit.rotation, rot, atol=1e-6)


def test_a_mirrored_point_set_is_flagged_as_a_reflection():
    src = gripper_points(0.05)
    fit = rigid_fit(src, src * np.array([1.0, 1.0, -1.0]) + [0.1, 0.0, 0.3])
    assert fit.reflected and np.linalg.det(fit.rotation) == pytest.approx(1.0) and fit.rms > 1e-3


def test_noise_moves_the_fit_little_and_bad_shapes_are_refused():
    rng = np.random.default_rng(0)
    rot, t = Rotation.from_euler("xyz", [3.0, 0.2, -1.0]).as_matrix(), np.array([0.3, -0.1, 0.2])
    noisy = points_in_world(rot, t, 0.04) + rng.normal(0, 0.001, (NUM_POINTS, 3))
    fit = rigid_fit(gripper_points(0.04), noisy)
    assert np.linalg.norm(fit.translation - t) < 0.002 and fit.rms < 0.002
    assert opening_of(noisy) == pytest.approx(0.04, abs=0.003)
    with pytest.raises(ValueError, match="N >= 3"):
        rigid_fit(np.zeros((2, 3)), np.zeros((2, 3)))


@pytest.fixture(scope="module")
def pd_trained(tmp_path_factory, compose_train):
    """The tiny PointPolicy trained 40 steps on 2 stand-in PD tracks of push_cube, and their start bank."""
    from roboreel.demos.synth import synthesize
    from roboreel.training.loop import Trainer
    from roboreel.training.startbank import demo_start_entries, write_bank

    root = tmp_path_factory.mktemp("pd")
    synthesize(root / "human", "push_cube", "PD", [0, 1], width=64, height=64, cameras=("front",), depth=False, log=None)
    ckpts = root / "checkpoints"
    cfg = compose_train("policy=point_policy_tiny", "suite=PD", "train.tasks=[push_cube]", "train.demo_ids=[0,1]",
                        f"data.root={root}", f"checkpoints_dir={ckpts}", "logger=none", "train.threads=1",
                        "train.steps=40", "train.checkpoint_every=20", "train.batch_size=16")
    trainer = Trainer(cfg)
    trainer.run()
    write_bank(root / "bank", "push_cube", False, demo_start_entries(root / "human", "push_cube", "PD", [0, 1]), "test")
    return root, ckpts, trainer


def test_training_writes_one_model_per_task_and_refuses_several(pd_trained, compose_train):
    from roboreel.training.loop import Trainer

    root, ckpts, trainer = pd_trained
    assert (ckpts / "point_policy_tiny/PD/push_cube/last.pt").is_file() and trainer.step == 40
    assert trainer.data.summary()["push_cube"]["demos"] == 2
    cfg = compose_train("policy=point_policy_tiny", "suite=PD", "train.tasks=[push_cube,close_drawer]",
                        f"data.root={root}", f"checkpoints_dir={ckpts}", "logger=none")
    with pytest.raises(ValueError, match="one model per task"):
        Trainer(cfg)


def test_a_pd_cell_from_the_demos_own_starts(pd_trained, compose, tmp_path):
    """run.py evaluates the checkpoint on the PD suite from the demos' start states (2 rollouts)."""
    import json

    import roboreel

    root, ckpts, _ = pd_trained
    cfg = compose("suite=PD", "suite.setting=clean", "task=push_cube", "policy=point_policy_tiny",
                  f"checkpoints_dir={ckpts}", f"data.root={root}", f"bank.data_dir={root / 'bank'}",
                  "eval.rollouts=2", "task.max_episode_steps=24", f"results_dir={tmp_path}", "eval.progress_bar=false")
    roboreel.run(cfg)
    recs = [json.loads(x) for x in (tmp_path / "PD-clean/point_policy_tiny/push_cube/run0.jsonl").read_text().splitlines()]
    assert len(recs) == 2 and all(r["error"] is None and r["steps"] == 24 for r in recs)
    assert recs[0]["policy_info"]["queries"] == 6 and recs[0]["demo_id"] is None
    assert recs[0]["versions"]["policy_checkpoint_step"] == 40


def test_point_policy_state_is_per_sub_env(pd_trained, compose):
    """The batched contract's policy-isolation check: sub-env 0's rollout (start 0) is the same
    whatever sub-env 1 starts from (its keypoint history is its own)."""
    from roboreel.banks.bank import EvaluationBank
    from roboreel.config import build
    from roboreel.policies.base import Episode
    from roboreel.protocol.cell import RolloutSpec
    from roboreel.protocol.rollout import RolloutLoop
    from roboreel.protocol.simenvs import CPUEnvs
    from roboreel.tasks import make_env

    root, ckpts, _ = pd_trained
    cfg = compose("suite=PD", "task=push_cube", "policy=point_policy_tiny", f"checkpoints_dir={ckpts}",
                  "task.max_episode_steps=16")
    bank = EvaluationBank("push_cube", False, data_dir=root / "bank")
    envs = CPUEnvs([make_env("push_cube", max_episode_steps=16), make_env("push_cube", max_episode_steps=16)])

    def sub_env0(other: int):
        policy = build(cfg.policy.model)
        spec = envs.spec("push_cube", 16)
        policy.setup(spec)
        specs = [RolloutSpec(0, 0, 0, None), RolloutSpec(0, 1, other, None)]

        def episode(s, i):
            return Episode("push_cube", "", None, spec.action_space(), bank.entry(s.bank_entry).seed)

        return dict(RolloutLoop(envs, policy, bank.entry, episode).run(specs))[specs[0]]

    try:
        a, b = sub_env0(1), sub_env0(0)
    finally:
        envs.close()
    assert a.error is None and a.action_sha256 == b.action_sha256 and a.final_state_sha256 == b.final_state_sha256
