"""UniSkill: its training windows, the skill swap, the frozen-encoder path and the reload.

Training, kill-and-resume, the run.py cell and sub-env isolation are in test_training.py
(parametrised over every tiny learned baseline).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from baselines.uniskill.isd import to_input
from baselines.uniskill.learner import aligned_frame, human_gap, neighbours


def test_demo_frames_are_aligned_by_progress():
    # Step 0 is the video's first frame, the task's mean last step its last; beyond: clamped.
    assert aligned_frame([0, 60, 119, 500], num_frames=240, mean_steps=120).tolist() == [0, 121, 239, 239]
    assert human_gap(8, num_frames=240, mean_steps=120) == 16 and human_gap(8, 5, 120) == 1


def test_skill_swap_stays_within_the_task_and_near_in_progress(tiny_uniskill):
    _, _, trainer = tiny_uniskill
    learner = trainer.learner
    task = np.array([0, 0, 1, 1, 0, 1])
    progress = np.array([0.1, 0.2, 0.1, 0.9, 0.8, 0.5])
    near = neighbours(np.concatenate([task, task]), np.concatenate([progress, progress]), 2)
    # Its own human window (same progress) first, then one at 0.1 away: sample 1 or its human window.
    assert near[0][0] == 6 and near[0][1] in (1, 7) and near[2].tolist()[0] == 8
    sources = learner.skill_sources(np.repeat(task, 200), np.repeat(progress, 200), np.random.default_rng(0))
    both = np.concatenate([np.repeat(task, 200)] * 2)
    assert np.all(both[sources] == np.repeat(task, 200))  # never another task's skill
    swapped = np.mean(sources != np.arange(len(sources)))
    k = learner.aug_num
    assert abs(swapped - k / (k + 1)) < 0.05  # "a probability set by the augmentation count"


def test_a_sample_is_the_observation_and_prediction_horizons(tiny_uniskill):
    _, _, trainer = tiny_uniskill
    data, learner = trainer.data, trainer.learner
    batch = learner.batch(data, np.random.default_rng(1), 16)
    s, h = learner.obs_steps, learner.horizon
    assert batch["images"]["front"].shape == (16, s, 32, 32, 3) and batch["proprio"].shape == (16, s, 36)
    assert batch["actions"].shape == (16, h, 8) and batch["pad"].shape == (16, h)
    assert batch["robot_pair"].shape == batch["human_pair"].shape == (16, 2, 32, 32, 3)
    ep = data.data[0].episodes[0]
    rows = [np.flatnonzero((batch["proprio"][i, -1] == ep.proprio).all(1)) for i in range(16)]
    assert any(len(found) == 1 for found in rows)
    for i, found in enumerate(rows):
        if len(found) == 1:  # a sample of episode 0 at step t: actions t-1 ... t+14, padded outside
            t = int(found[0])
            steps = np.arange(t - 1, t - 1 + h)
            assert np.array_equal(batch["pad"][i], (steps < 0) | (steps >= ep.steps))
            assert np.array_equal(batch["actions"][i], ep.actions[np.clip(steps, 0, ep.steps - 1)])


def test_reloaded_policy_samples_the_trained_ema_model(tiny_uniskill):
    from baselines.uniskill.policy import UniSkillPolicy

    _, ckpts, trainer = tiny_uniskill
    policy = UniSkillPolicy(str(ckpts / "uniskill_tiny/ND/last.pt"), name="uniskill_tiny")
    batch = trainer.learner.batch(trainer.data, np.random.default_rng(7), 3)

    def actions(net):
        net.eval()
        with torch.no_grad():
            skill = net.skill(to_input(torch.from_numpy(batch["human_pair"]), torch.from_numpy(batch["human_depth"])))
            inputs = net.policy_inputs({c: torch.from_numpy(batch["images"][c]) for c in net.cameras},
                                       torch.from_numpy(batch["proprio"]), skill)
            return net.sample_actions(inputs, torch.randn(3, 16, 8, generator=torch.Generator().manual_seed(0)))

    assert torch.equal(actions(trainer.ema.model), actions(policy.net))
    assert actions(policy.net).shape == (3, 8, 8)
    assert "forward-dynamics stand-in" in policy.provenance()["weights"]


def test_a_pretrained_isd_is_loaded_frozen_and_a_wrong_one_named(tiny_uniskill, tmp_path):
    from baselines.uniskill.learner import UniSkillLearner

    _, _, trainer = tiny_uniskill
    path = tmp_path / "isd.pt"
    torch.save(trainer.model.isd.state_dict(), path)
    args = {**trainer.learner.model_args(), "pretrained": str(path)}
    learner = UniSkillLearner(args["isd"], args["diffusion"], args["cameras"], args["image_size"],
                              args["skill_gap"], fdm_size=args["fdm_size"], pretrained=str(path))
    model = learner.build_model(trainer.data.stats, ["pick_cube"])
    assert model.frozen_isd and not any(p.requires_grad for p in model.isd.parameters())
    assert torch.equal(model.isd.head.weight, trainer.model.isd.head.weight)
    assert learner.weights_note.startswith(f"ISD encoder from {path} (frozen)")
    loss, parts = learner.loss(model, learner.batch(trainer.data, np.random.default_rng(0), 4))
    assert parts["loss_fdm"] == 0.0 and loss.requires_grad
    wrong = tmp_path / "wrong.pt"
    torch.save({"head.weight": torch.zeros(3, 3)}, wrong)
    with pytest.raises(ValueError, match="does not fit this ISD encoder.*policy.net.isd"):
        UniSkillLearner(args["isd"], args["diffusion"], pretrained=str(wrong), image_size=32).build_model(
            trainer.data.stats, ["pick_cube"])
