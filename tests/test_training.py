"""train.py and the learned baselines: data guards, kill-and-resume, reload, evaluation through run.py."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

import roboreel
from roboreel.training import CheckpointError, LeakageError, TrainingDataError
from roboreel.training.loggers import read_metrics
from tests.conftest import REPO, TINY_STEPS, eval_overrides, sub_env0_outcomes, train_overrides


def test_training_set_pairs_each_step_with_a_video_of_its_task(tiny_vid2robot):
    _, _, trainer = tiny_vid2robot
    data = trainer.data
    assert data.summary()["pick_cube"]["episodes"] == 2 and data.summary()["pick_cube"]["prompts"] == 2
    batch = data.sample(np.random.default_rng(0), 6, state_frames=2, chunk=4, prompt_frames=3,
                        robot_video_frames=3, prompts_per_task=2)
    assert batch["state"]["front"].shape == (6, 2, 32, 32, 3) and batch["state"]["hand"].shape == (6, 2, 32, 32, 3)
    assert batch["prompt"].shape == (2, 3, 32, 32, 3) and set(batch["prompt_index"]) <= {0, 1}
    assert batch["actions"].shape == (6, 4, 8) and batch["proprio"].shape == (6, 36)
    assert data.signature == dict(robot_uids="roboreel_panda_lowpoly", camera_size=[64, 64],
                                  cameras=["front", "hand"], control_freq=30, control_mode="pd_joint_pos",
                                  demo_size=[64, 64], demo_cameras=["front"])
    # The actions are what was recorded: chunk k of step t is action t + k (the last repeated).
    ep = data.data[0].episodes[0]
    assert np.all(ep.actions >= data.stats["action_min"]) and np.all(ep.actions <= data.stats["action_max"])
    # With a stride, the history is what an open-loop chunk executor shows: steps t-4, t (clamped at 0).
    strided = data.sample(np.random.default_rng(1), 12, state_frames=2, chunk=4, prompt_frames=3, state_stride=4)
    checked = 0
    for i in range(12):
        found = np.flatnonzero((strided["proprio"][i] == ep.proprio).all(1))
        if len(found) == 1:
            t, checked = int(found[0]), checked + 1
            assert np.array_equal(strided["state"]["front"][i], ep.frames["front"][[max(t - 4, 0), t]])
    assert checked > 0


@pytest.mark.parametrize("policy", ["oracle", "seedo"])
def test_a_policy_without_a_learner_is_refused_naming_those_with_one(compose_train, tmp_path, policy):
    from roboreel.training.loop import NotTrainableError, Trainer

    with pytest.raises(NotTrainableError, match=rf"policy={policy} has no learner.*trains: .*uniskill_tiny.*vid2robot_tiny") as err:
        Trainer(compose_train(f"policy={policy}", f"checkpoints_dir={tmp_path}"))
    assert "oracle" not in str(err.value).split("trains: ")[1] and not list(tmp_path.iterdir())


@pytest.mark.parametrize("override, error, match", [
    ("policy.pretrained={tmp}/vit.pt", FileNotFoundError, r"policy.pretrained=.*vit\.pt: no such file.*null starts from random"),
    ("train.device=tpu", ValueError, "train.device=tpu is no torch device.*auto, cpu, cuda"),
])
def test_missing_weights_or_a_bad_device_are_named_before_the_data_is_read(compose_train, tmp_path, override, error,
                                                                            match):
    from roboreel.training.loop import Trainer

    with pytest.raises(error, match=match):  # no data under data.root: the data would be refused otherwise
        Trainer(compose_train("policy=vid2robot_tiny", override.format(tmp=tmp_path), f"data.root={tmp_path / 'no_data'}",
                              f"checkpoints_dir={tmp_path / 'ckpt'}"))
    assert not (tmp_path / "ckpt").exists()


def test_loaders_refuse_evaluation_data_and_name_the_fix(standin_data, compose_train, tmp_path):
    from roboreel.training.data import TrainingSet

    cfg = compose_train(*train_overrides(standin_data, tmp_path))
    with pytest.raises(LeakageError, match="evaluation ids"):
        TrainingSet.load(cfg.suite, ["pick_cube"], standin_data, ("front", "hand"), (32, 32), demo_ids=[0, 80])
    # A robot episode started from a bank seed is refused, not skipped.
    root = tmp_path / "leaky"
    shutil.copytree(standin_data / "robot", root / "robot")
    meta = root / "robot/pick_cube/ND/episode_000000/meta.json"
    meta.write_text(json.dumps({**json.loads(meta.read_text()), "seed": 1_000_003}))
    with pytest.raises(LeakageError, match="bank seed"):
        TrainingSet.load(cfg.suite, ["pick_cube"], root, ("front", "hand"), (32, 32), demo_ids=[0])
    with pytest.raises(TrainingDataError, match="python -m roboreel.collect task=open_lid"):
        TrainingSet.load(cfg.suite, ["open_lid"], standin_data, ("front", "hand"), (32, 32), demo_ids=[0])


def _train_cmd(root, ckpts, *extra, policy="vid2robot_tiny"):
    return [sys.executable, str(REPO / "train.py"), *train_overrides(root, ckpts, *extra, policy=policy)]


# The resume path is the loop's, shared by every learner: CI runs it once (the uniskill run, a
# minute on two cores, is in the slow set, `make test-all`).
@pytest.mark.parametrize("tiny_learned", ["vid2robot_tiny", pytest.param("uniskill_tiny", marks=pytest.mark.slow)],
                         indirect=True)
def test_sigkilled_training_resumes_to_the_same_losses(tiny_learned, tmp_path):
    """Killed mid-run (SIGKILL), a run resumes from its last checkpoint and logs the losses of
    the uninterrupted run (the shared tiny run: TINY_STEPS steps; here a checkpoint every 5)."""
    name, root, _, trainer = tiny_learned
    steps = TINY_STEPS[name]
    reference = {r["step"]: r["loss"] for r in read_metrics(trainer.out)}
    args = (f"train.steps={steps}", "train.checkpoint_every=5", "train.log_every=1")
    proc = subprocess.Popen(_train_cmd(root, tmp_path, *args, policy=name),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    out = tmp_path / name / "ND"
    deadline = time.time() + 300
    while time.time() < deadline and not any(r["step"] >= 7 for r in read_metrics(out)):
        assert proc.poll() is None, "training ended before it could be killed"
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    killed_at = max(r["step"] for r in read_metrics(out))
    saved = torch.load(out / "last.pt", weights_only=False)["step"]
    assert 7 <= killed_at < steps and saved in (5, 10) and saved <= killed_at
    done = subprocess.run(_train_cmd(root, tmp_path, *args, policy=name), capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    resumed = {r["step"]: r["loss"] for r in read_metrics(out)}
    after = [step for step in reference if step > saved]  # the reference run logs every 10th step
    assert after and steps in after
    for step in after:
        assert resumed[step] == pytest.approx(reference[step], abs=1e-6), step


def test_overwrite_moves_the_old_run_aside_with_its_curves(tiny_vid2robot, compose_train, tmp_path):
    """Another config in the same folder is refused; with train.overwrite=true the old weights,
    metrics and loss plot are moved aside together, so the new run's curves are its own."""
    from roboreel.training.loop import Trainer

    root, ckpts, trainer = tiny_vid2robot
    shutil.copytree(trainer.out, tmp_path / "vid2robot_tiny/ND")
    same = Trainer(compose_train(*train_overrides(root, tmp_path, "train.checkpoint_every=10")))
    same.resume()
    assert same.step == trainer.step  # the same config takes the run up
    args = (*train_overrides(root, tmp_path, "train.checkpoint_every=10"), "policy.learner.lr=1e-3")
    with pytest.raises(ValueError, match="train.overwrite=true"):
        Trainer(compose_train(*args)).resume()
    fresh = Trainer(compose_train(*args, "train.overwrite=true"))
    fresh.resume()
    assert fresh.step == 0
    out = tmp_path / "vid2robot_tiny/ND"
    assert not (out / "last.pt").exists() and not (out / "metrics.jsonl").exists()
    stamps = {p.name.split(".")[-2] for p in out.glob("*.bak")}
    assert len(stamps) == 1 and {p.name.split(".")[0] for p in out.glob("*.bak")} >= {"last", "metrics"}


def test_a_torn_or_missing_checkpoint_is_never_loaded(tiny_vid2robot, tmp_path):
    from baselines.vid2robot.policy import Vid2RobotPolicy
    from roboreel.training.checkpoint import load

    with pytest.raises(CheckpointError, match="python train.py policy=vid2robot_tiny suite=ND"):
        Vid2RobotPolicy(str(tmp_path / "none.pt"), name="vid2robot_tiny")
    _, ckpts, _ = tiny_vid2robot
    torn = tmp_path / "last.pt"
    torn.write_bytes((ckpts / "vid2robot_tiny/ND/last.pt").read_bytes()[:5000])
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        load(torn)


def test_reloaded_policy_acts_as_the_trained_model(tiny_vid2robot):
    """The checkpoint, loaded by the evaluation policy, gives the trained model's logits on a fixed batch."""
    from baselines.vid2robot.policy import Vid2RobotPolicy

    _, ckpts, trainer = tiny_vid2robot
    batch = trainer.learner.batch(trainer.data, np.random.default_rng(7), 4)
    policy = Vid2RobotPolicy(str(ckpts / "vid2robot_tiny/ND/last.pt"), name="vid2robot_tiny")

    def logits(net):
        net.eval()
        with torch.no_grad():
            lat, _ = net.encode_prompt(torch.from_numpy(batch["prompt"]))
            state, _ = net.encode_state([torch.from_numpy(batch["state"][c]) for c in ("front", "hand")])
            return net.action_logits(lat[torch.from_numpy(batch["prompt_index"])], state,
                                     net.normalise_proprio(torch.from_numpy(batch["proprio"])))

    assert torch.equal(logits(trainer.model), logits(policy.net))
    assert policy.provenance()["checkpoint_step"] == 30 and len(policy.provenance()["checkpoint_sha256"]) == 64


def test_a_policy_executing_part_of_its_chunk_still_sees_frames_a_chunk_apart(tiny_vid2robot):
    """`execute=k` looks every k steps, and its history shows steps t, t-C, ... as training sampled them."""
    from baselines.vid2robot.policy import Vid2RobotPolicy
    from roboreel.policies.base import EnvSpec, Episode

    _, ckpts, _ = tiny_vid2robot
    path = str(ckpts / "vid2robot_tiny/ND/last.pt")
    with pytest.raises(ValueError, match="must divide the chunk"):
        Vid2RobotPolicy(path, execute=3)
    spec = EnvSpec(1, -np.ones(8), np.ones(8), 36, ("front", "hand"), (32, 32), "cpu", 30)
    for execute in (None, 1):
        policy = Vid2RobotPolicy(path, execute=execute, allow_visual_mismatch=True)
        chunk, seen, encode = policy.net.chunk, [], policy.net.encode_state
        policy.net.state_frames = 3  # the tiny preset keeps one frame; the rule is the same for any number

        def record(state, encode=encode, seen=seen):
            seen.append(state[0][0, :, 0, 0, 0].tolist())  # which step each history frame is from
            return encode([s[:, -1:] for s in state])

        policy.net.encode_state = record
        policy.setup(spec)
        policy.reset([Episode("pick_cube", "", None, None, 0)], np.arange(1))
        for t in range(0, 2 * chunk + 1, execute or chunk):
            frame = np.full((1, 32, 32, 3), t, np.uint8)
            obs = {"images": {"front": frame, "hand": frame}, "proprio": np.zeros((1, 36), np.float32)}
            assert policy.act(obs, np.arange(1)).shape == (1, execute or chunk, 8)
        assert seen[0] == [0, 0, 0] and seen[-1] == [0, chunk, 2 * chunk]
    assert seen[chunk + 1] == [0, 1, chunk + 1]


def test_other_visuals_are_refused_unless_allowed(tiny_vid2robot):
    from baselines.vid2robot.policy import Vid2RobotPolicy
    from roboreel.policies.base import EnvSpec
    from roboreel.policies.learned import VisualMismatchError

    _, ckpts, _ = tiny_vid2robot
    spec = EnvSpec(1, -np.ones(8), np.ones(8), 36, ("front", "hand"), (224, 224), "cpu", 30,
                   robot_uids="roboreel_panda")
    with pytest.raises(VisualMismatchError, match="camera size.*robot visuals|robot visuals.*camera size"):
        Vid2RobotPolicy(str(ckpts / "vid2robot_tiny/ND/last.pt")).setup(spec)
    allowed = Vid2RobotPolicy(str(ckpts / "vid2robot_tiny/ND/last.pt"), allow_visual_mismatch=True)
    allowed.setup(spec)
    assert "camera size" in allowed.provenance()["visual_mismatch"]


def test_two_rollout_cell_through_run_py_writes_records_and_a_table(tiny_learned, compose, tmp_path):
    name, root, ckpts, _ = tiny_learned
    cfg = compose(*eval_overrides(root, ckpts, tmp_path, "eval.rollouts=2", "eval.run=0",
                                  "task.max_episode_steps=40", policy=name))
    roboreel.run(cfg)
    recs = [json.loads(x) for x in (tmp_path / f"ND/{name}/pick_cube/run0.jsonl").read_text().splitlines()]
    assert len(recs) == 2 and all(r["error"] is None and r["steps"] == 40 for r in recs)
    assert recs[0]["versions"]["policy_preset"] == "tiny" and recs[0]["family"] == "implicit"
    assert recs[0]["versions"]["policy_checkpoint_step"] == TINY_STEPS[name] and recs[0]["demo_id"] == 80
    from roboreel.results import aggregate_results

    frame = aggregate_results(tmp_path, expected_runs=1, expected_rollouts=2, charts=False)["ND"]
    assert list(frame["policy"]) == [name] and list(frame["family"]) == ["implicit"]
    tex = (tmp_path / "ND/table.tex").read_text()
    display = {"vid2robot_tiny": "Vid2Robot", "uniskill_tiny": "UniSkill"}[name]
    assert "Smoke table: 1 run of 2 rollouts" in tex and f"{display} (tiny preset): the tiny preset" in tex


def test_learned_policy_state_is_per_sub_env(tiny_learned, compose):
    """Batched over two sub-envs, what sub-env 0 does never depends on the video sub-env 1 is shown
    (the batched contract's policy-isolation check, for each learned baseline)."""
    name, root, ckpts, _ = tiny_learned
    cfg = compose(*eval_overrides(root, ckpts, "/tmp/unused", "task.max_episode_steps=12", policy=name))
    a, b = sub_env0_outcomes(cfg, root)
    assert a.error is None and a.action_sha256 == b.action_sha256 and a.final_state_sha256 == b.final_state_sha256


def test_relative_bins_decode_to_the_absolute_action(tiny_vid2robot):
    """With `relative`, bins hold action - current joints; decoding adds the joints back."""
    from baselines.vid2robot.learner import build_net, discretize

    _, _, trainer = tiny_vid2robot
    net = build_net(dict(trainer.learner.net, relative=True), ("front", "hand"), ["pick_cube"], trainer.data.stats)
    batch = trainer.learner.batch(trainer.data, np.random.default_rng(3), 5)
    proprio, actions = torch.from_numpy(batch["proprio"]), torch.from_numpy(batch["actions"])
    k = discretize(actions - net.action_reference(proprio)[:, None], net.bin_low, net.bin_high, net.bins)
    logits = torch.nn.functional.one_hot(k, net.bins).float()
    half_bin = (net.bin_high - net.bin_low) / (net.bins - 1) / 2
    assert torch.all((net.decode(logits, proprio) - actions).abs() <= half_bin + 1e-5)
    absolute = torch.from_numpy(trainer.data.stats["action_max"] - trainer.data.stats["action_min"]) / 510
    assert torch.all(half_bin[:7] < absolute[:7])  # finer than absolute bins on every arm joint


def test_proprio_keys_hide_the_rest_of_the_proprio_from_the_network(tiny_vid2robot):
    """`net.proprio_keys`: the logits do not move when a part left out (the previous action, the
    velocities; the arm joints when only the fingers are read) changes, and do move when a part kept
    does; a wrong name is refused."""
    from baselines.vid2robot.learner import build_net
    from roboreel.tasks.proprio import PROPRIO_LAYOUT, PROPRIO_VIEWS

    _, _, trainer = tiny_vid2robot
    net = build_net(dict(trainer.learner.net, proprio_keys=["qpos", "tcp_pos", "tcp_quat"]), ("front", "hand"),
                    ["pick_cube"], trainer.data.stats).eval()
    latents = torch.randn(2, 4, net.to_model.out_features)
    proprio = torch.randn(2, 36)
    with torch.no_grad():
        base = net.action_logits(latents, latents, proprio)
        for hidden in ("qvel", "prev_action", "tcp_lin_vel"):
            moved = proprio.clone()
            moved[:, PROPRIO_LAYOUT[hidden]] += 5.0
            assert torch.equal(net.action_logits(latents, latents, moved), base), hidden
        moved = proprio.clone()
        moved[:, PROPRIO_LAYOUT["qpos"]] += 5.0
        assert not torch.allclose(net.action_logits(latents, latents, moved), base)
    fingers = build_net(dict(trainer.learner.net, proprio_keys=["finger_qpos"]), ("front", "hand"),
                        ["pick_cube"], trainer.data.stats).eval()
    with torch.no_grad():
        base = fingers.action_logits(latents, latents, proprio)
        moved = proprio.clone()
        moved[:, PROPRIO_VIEWS["arm_qpos"]] += 5.0
        assert torch.equal(fingers.action_logits(latents, latents, moved), base)
        moved[:, PROPRIO_VIEWS["finger_qpos"]] += 5.0
        assert not torch.allclose(fingers.action_logits(latents, latents, moved), base)
    with pytest.raises(ValueError, match="unknown \\['joints'\\].*qpos"):
        build_net(dict(trainer.learner.net, proprio_keys=["joints"]), ("front",), ["pick_cube"], trainer.data.stats)


def test_expectation_decoding_averages_the_arm_bins_and_keeps_the_gripper_command(tiny_vid2robot):
    """`policy.model.decoding=expectation`: the arm joints at the softmax mean of their bins
    (so a hold-or-move tie moves a little), the gripper at its argmax."""
    _, _, trainer = tiny_vid2robot
    net, bins = trainer.model, trainer.model.bins
    logits = torch.full((1, 1, 8, bins), -1e9)
    logits[..., 10], logits[..., 30] = 0.0, 0.0  # two equally likely bins per dimension
    proprio = torch.zeros(1, 36)
    arg, exp = net.decode(logits, proprio), net.decode(logits, proprio, "expectation")
    step = (net.bin_high - net.bin_low) / (bins - 1)
    assert torch.allclose(arg[0, 0], net.bin_low + 10 * step)  # argmax: the first of the tie
    assert torch.allclose(exp[0, 0, :7], (net.bin_low + 20 * step)[:7], atol=1e-5)
    assert exp[0, 0, 7] == arg[0, 0, 7]
    with pytest.raises(ValueError, match="argmax or expectation"):
        net.decode(logits, proprio, "mode")


def test_conv_stem_keeps_the_vit_tokens_and_refuses_strides_that_miss_the_patch(tiny_vid2robot):
    """`net.stem`: torchvision's convolutional stem in place of the patchify, the same token
    grid (so everything after the ViT is unchanged); strides that do not make the patch are
    refused with the rule in the message."""
    from baselines.vid2robot.learner import build_net

    _, _, trainer = tiny_vid2robot
    net, size, patch = dict(trainer.learner.net), trainer.learner.net["image_size"], trainer.learner.net["patch_size"]
    plain = build_net(net, ("front", "hand"), ["pick_cube"], trainer.data.stats)
    stem = [[8, 4, 4]] + [[16, 3, 2]] * (int(np.log2(patch)) - 2)
    stemmed = build_net(dict(net, stem=stem), ("front", "hand"), ["pick_cube"], trainer.data.stats)
    frames = torch.randint(0, 255, (2, 3, size, size, 3), dtype=torch.uint8)
    assert stemmed.frame_tokens(frames).shape == plain.frame_tokens(frames).shape
    assert any(isinstance(m, torch.nn.GroupNorm) for m in stemmed.vit.modules())
    with pytest.raises(ValueError, match="must multiply to patch_size"):
        build_net(dict(net, stem=stem + [[16, 3, 2]]), ("front", "hand"), ["pick_cube"], trainer.data.stats)
