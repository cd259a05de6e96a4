"""Vid2Robot's prompt-swap hinge (`learner.prompt_swap_weight`): each sample's action must be less likely
under another task's prompt than under its own."""

from __future__ import annotations

import numpy as np
import torch


def _learner_and_net(compose_train, weight: float, margin: float = 0.5):
    from roboreel.config import build

    cfg = compose_train("policy=vid2robot_tiny", "suite=ND", f"+policy.learner.prompt_swap_weight={weight}",
                        f"+policy.learner.prompt_swap_margin={margin}")
    learner = build(cfg.policy.learner)
    stats = dict(delta_min=np.full(8, -0.2), delta_max=np.full(8, 0.2), action_min=np.full(8, -3.0),
                 action_max=np.full(8, 3.0), proprio_mean=np.zeros(36), proprio_std=np.ones(36))
    torch.manual_seed(0)
    return learner, learner.build_model(stats, ["pick_cube", "push_cube"])


def _batch(net, rng, tasks=(0, 1, 0, 1, 1, 0)):
    """A batch of four clips (two a task) and one sample per entry of `tasks`."""
    b, size = len(tasks), net.vit.vit.image_size
    clip_task = np.array([0, 0, 1, 1])
    prompt_index = np.array([rng.choice(np.flatnonzero(clip_task == t)) for t in tasks])
    frames = lambda *shape: rng.integers(0, 255, (*shape, size, size, 3), dtype=np.uint8)  # noqa: E731
    return dict(prompt=frames(4, net.prompt_frames), prompt_index=prompt_index, task_index=np.asarray(tasks),
                proprio=rng.normal(0, 0.1, (b, 36)).astype(np.float32),
                actions=rng.normal(0, 0.05, (b, net.chunk, 8)).astype(np.float32),
                state={c: frames(b, net.state_frames) for c in ("front", "hand")},
                robot_video=frames(b, net.prompt_frames))


def test_each_sample_is_handed_a_clip_of_another_task_or_none():
    from baselines.vid2robot.learner import other_task_clips

    rng = np.random.default_rng(0)
    prompt_index, task_index = np.array([0, 1, 2, 2, 0]), np.array([0, 0, 1, 1, 0])
    for _ in range(20):
        other = other_task_clips(prompt_index, task_index, rng)
        assert list(other[[0, 1, 4]]) == [2, 2, 2] and set(other[[2, 3]]) <= {0, 1}
    assert list(other_task_clips(np.array([0, 1]), np.array([0, 0]), rng)) == [-1, -1]  # one task: no swap


def test_the_hinge_is_trained_only_when_asked_and_reaches_the_prompt(compose_train):
    from baselines.vid2robot.learner import other_task_clips

    off, net = _learner_and_net(compose_train, 0.0)
    _, parts = off.loss(net, _batch(net, np.random.default_rng(3)))
    assert "loss_swap" not in parts  # the paper's four losses, unchanged

    on, net = _learner_and_net(compose_train, 1.0, margin=5.0)  # a margin no untrained net meets
    batch = _batch(net, np.random.default_rng(3))
    batch["other_prompt_index"] = other_task_clips(batch["prompt_index"], batch["task_index"], np.random.default_rng(1))
    torch.manual_seed(0)
    loss, parts = on.loss(net, batch)
    assert parts["loss_swap"] > 4.0 and abs(parts["loss_swap"] - (5.0 - parts["swap_gap"])) < 1e-4
    torch.manual_seed(0)
    plain, _ = off.loss(net, batch)  # the same net and batch, the hinge off
    assert abs(float(loss - plain) - parts["loss_swap"] / 4) < 1e-4  # it is in the loss the optimiser sees

    met, net = _learner_and_net(compose_train, 1.0, margin=-100.0)  # every gap above it: nothing to push
    _, parts = met.loss(net, batch)
    assert parts["loss_swap"] == 0.0
