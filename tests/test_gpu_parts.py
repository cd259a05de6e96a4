"""The gpu executor's parts that run on a CPU: its batched restore, and each sub-scene's own clutter.

ManiSkill's CPU simulation holds one sub-env, so the per-sub-scene distractor build the GPU uses
is run here on one, against the per-episode build the CPU executors use.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from roboreel.banks import EvaluationBank, restore
from roboreel.protocol.gpu import stack_states, wave_clutter
from roboreel.protocol.simenvs import state_sha256
from roboreel.tasks import make_env
from roboreel.tasks.distractors import PARKED_STATE


@pytest.fixture(scope="module")
def distracted():
    """pick_cube's distracted bank: an entry with one distractor and one with two."""
    bank = EvaluationBank("pick_cube", True)
    entries = [bank.entry(i) for i in range(20)]
    return bank, [next(e for e in entries if len(e.distractor_names) == n) for n in (1, 2)]


def test_gpu_restore_stacks_entry_states():
    bank = EvaluationBank("pick_cube", False)
    states = stack_states([bank.entry(i) for i in range(3)], "cpu")
    for group, named in bank.entry(0).state_dict().items():
        for name, row in named.items():
            assert states[group][name].shape == (3, row.shape[1])
            assert np.array_equal(states[group][name][1].numpy(), bank.entry(1).state_dict()[group][name][0].numpy())


def test_a_sub_scene_with_fewer_distractors_stacks_its_stand_in(distracted):
    _, (one, two) = distracted
    with pytest.raises(ValueError, match="hold different actors"):
        stack_states([one, two], "cpu")
    states = stack_states([one, two], "cpu", fill={"actors/distractor_1": PARKED_STATE, "actors/distractor_4": PARKED_STATE})
    assert "distractor_4" not in states["actors"]  # no entry has it: nothing to set
    rows = states["actors"]["distractor_1"].numpy()
    assert np.array_equal(rows[0], PARKED_STATE) and np.array_equal(rows[1], two.state["actors/distractor_1"])
    assert np.array_equal(states["actors"]["distractor_0"][0].numpy(), one.state["actors/distractor_0"])


def test_a_wave_rebuilds_the_clutter_only_when_it_changes(distracted):
    _, (one, two) = distracted
    built = wave_clutter([[], []], [0, 1], [one, two], 2)
    assert built == [one.distractor_names, two.distractor_names]
    assert wave_clutter(built, [0, 1], [one, two], 2) == built  # the same wave again: no rebuild
    assert wave_clutter(built, [1], [two], 2) == built  # a partial reset into the same clutter
    with pytest.raises(ValueError, match="restoring 1 of 2 sub-envs with other distractors"):
        wave_clutter(built, [0], [two], 2)


def test_a_stand_in_is_left_out_of_the_final_state_digest(distracted):
    _, (one, _) = distracted
    state = one.state_dict()
    padded = {**state, "actors": {**state["actors"], "distractor_1": torch.from_numpy(PARKED_STATE[None].copy())}}
    assert state_sha256(padded) != state_sha256(state)
    assert state_sha256(padded, skip={"actors/distractor_1"}) == state_sha256(state)


def test_distractors_built_per_sub_scene_keep_the_physics_and_pixels_of_the_per_episode_build(distracted):
    """The GPU's build (slot k one actor merged over the sub-scenes, a stand-in in each slot a sub-scene
    lacks) on one CPU sub-env, three slots: after the exact restore of a one- and a two-distractor entry
    and 20 random steps, the same state (stand-ins aside, still parked) and the same front image as
    the per-episode build."""
    _, entries = distracted
    env = make_env("pick_cube", distract=True, cameras=("front",), camera_width=64, camera_height=64)
    try:
        for e in entries:
            actions = np.random.default_rng(e.index).uniform(env.action_space.low, env.action_space.high, (20, 8))
            got = []
            for per_scene in (False, True):
                if per_scene:
                    obs, _ = env.reset(seed=e.seed, options=dict(
                        reconfigure=True, distractor_scenes=[e.distractor_names], distractor_slots=3,
                        reset_to_env_states=dict(env_states=e.state_dict())))
                    assert env.unwrapped.distractor_scenes == [e.distractor_names]
                else:
                    obs, _ = restore(env, e)
                for a in actions.astype(np.float32):
                    obs, *_ = env.step(a)
                state = env.unwrapped.get_state_dict()
                stand_ins = {f"actors/distractor_{k}" for k in range(len(e.distractor_names), 3)} if per_scene else set()
                for key in stand_ins:
                    assert np.array_equal(state["actors"][key.split("/")[1]][0].numpy(), PARKED_STATE)
                got.append((state_sha256(state, skip=stand_ins), obs["sensor_data"]["front_camera"]["rgb"][0].numpy()))
            assert got[0][0] == got[1][0], e.distractor_names
            assert np.array_equal(got[0][1], got[1][1]), e.distractor_names
        with pytest.raises(ValueError, match="placed by the bank entries' states"):
            env.reset(seed=1, options=dict(reconfigure=True, distractor_scenes=[["banana"]]))
    finally:
        env.close()


def test_batched_keypoints_are_the_per_env_ones_on_every_task():
    """What the gpu executor hands a keypoint policy (from ManiSkill's batched poses) is what the CPU
    executors hand it (SAPIEN's poses, one env), after a few random steps, on every task."""
    from roboreel.demos.synth import keypoints_batch, keypoints_now
    from roboreel.tasks import TASKS

    for task in TASKS:
        env = make_env(task)
        try:
            env.reset(seed=3)
            for a in np.random.default_rng(3).uniform(env.action_space.low, env.action_space.high, (5, 8)):
                env.step(a.astype(np.float32))
            _, _, points = keypoints_now(env.unwrapped)
            batch = keypoints_batch(env.unwrapped, np.array([0]))
            assert batch.shape == (1, *points.shape) and batch.dtype == np.float32
            np.testing.assert_allclose(batch[0], points, atol=1e-6, err_msg=task)
        finally:
            env.close()


@pytest.mark.parametrize("setting, policy", [("clean", "zero"), ("distract", "random")])
def test_the_gpu_envs_on_one_cpu_sub_env_give_the_serial_records(compose, setting, policy):
    """`GPUEnvs` run on ManiSkill's CPU simulation (one sub-env, the loop in its batched form, one
    wave a rollout): its batched restore (with the wave's clutter built per sub-scene), proprio,
    held actions, success and final-state digest give the serial executor's records."""
    from roboreel.protocol.cell import RolloutSpec
    from roboreel.protocol.gpu import GPUEnvs
    from roboreel.protocol.worker import RolloutWorker

    cfg = compose("suite=PD", f"suite.setting={setting}", "eval.progress_bar=false", f"policy={policy}",
                  "task.max_episode_steps=25")
    template = dict(task="pick_cube", suite=f"PD-{setting}", policy=policy, config_hash="test")
    specs = [RolloutSpec(0, i, i, None) for i in range(3)]
    runs = {}
    for name, envs in (("serial", None), ("gpu", lambda c, cams: GPUEnvs(c, cams, num_envs=1, sim_backend="physx_cpu"))):
        worker = RolloutWorker(cfg, template, envs=envs)
        try:
            runs[name] = [rec for spec in specs for rec in worker.run([spec], refill=False)]
        finally:
            worker.close()
    keys = ("bank_entry", "steps", "success", "success_once", "failure_reason", "error", "progress", "action_sha256",
            "final_state_sha256")
    assert [[getattr(r, k) for k in keys] for r in runs["gpu"]] == [[getattr(r, k) for k in keys] for r in runs["serial"]]
    assert all(r.error is None and r.final_state_sha256 for r in runs["gpu"])


def test_an_unreachable_or_unloadable_gpu_physx_library_stops_the_job_naming_the_fix(compose, tmp_path, monkeypatch):
    """SAPIEN fetches its GPU PhysX library from GitHub at first use: on a CUDA machine with no
    route there (this workplace's GPU machines, an offline compute node) the job stops before any
    record, naming the file, the URL and where to unzip it; a library that is there but does not
    load is named as that."""
    import requests
    import sapien

    import roboreel
    from roboreel.protocol.physx import GPUUnavailable

    if sapien.physx.is_gpu_enabled():
        pytest.skip("SAPIEN's GPU PhysX is loaded in this process")

    def offline(url, *args, **kwargs):
        raise requests.ConnectionError(f"Failed to resolve 'github.com' for {url}")

    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))  # no library there: SAPIEN asks GitHub
    monkeypatch.setattr(requests, "get", offline)
    match = (r"libPhysXGpu_64\.so.*https://github\.com/sapien-sim/physx-precompiled/releases/download/.*linux-so\.zip"
             r".*ConnectionError.*unzip it into .*home/\.sapien/physx/")
    with pytest.raises(GPUUnavailable, match=match):
        roboreel.run(compose("suite=PD", "suite.setting=clean", "eval.progress_bar=false", "eval.executor=gpu",
                             "policy=zero", f"results_dir={tmp_path / 'results'}"))
    assert not list(tmp_path.glob("results/**/*.jsonl"))
    # Fetched but not loadable (no libcuda.so here; elsewhere, a file that is no library): the load is named.
    (lib,) = (tmp_path / "home/.sapien/physx").glob("*/")
    (lib / "libPhysXGpu_64.so").write_bytes(b"not a library")
    with pytest.raises(GPUUnavailable, match=r"could not load its GPU PhysX library .*libPhysXGpu_64\.so.*libcuda\.so"):
        roboreel.run(compose("suite=PD", "suite.setting=clean", "eval.progress_bar=false", "eval.executor=gpu",
                             "policy=zero", f"results_dir={tmp_path / 'results'}"))


def test_the_gpu_envs_render_a_camera_policy_when_read_as_every_step_does(compose):
    """`GPUEnvs` on one CPU sub-env with a policy acting on its pixels (4-step chunks): cameras rendered
    when read (one call for every sub-scene) give the records, and the frames, of rendering every step."""
    from roboreel.protocol.cell import RolloutSpec
    from roboreel.protocol.gpu import GPUEnvs
    from roboreel.protocol.worker import RolloutWorker

    specs = [RolloutSpec(0, i, i, None) for i in range(2)]
    runs = {}
    for mode in ("every_step", "on_demand"):
        cfg = compose("suite=PD", "suite.setting=clean", "eval.progress_bar=false", "policy=zero",
                      "policy.model._target_=tests.policies.PixelChunkPolicy", "+policy.model.chunk=4",
                      "task.max_episode_steps=12", "env.camera_width=32", "env.camera_height=32",
                      f"eval.camera_render={mode}")
        template = dict(task="pick_cube", suite="PD-clean", policy="zero", config_hash="test")
        worker = RolloutWorker(cfg, template, envs=lambda c, cams: GPUEnvs(c, cams, num_envs=1, sim_backend="physx_cpu"))
        try:
            runs[mode] = [(r.action_sha256, r.final_state_sha256, r.steps, r.policy_info["frames_sha256"])
                          for spec in specs for r in worker.run([spec], refill=False)]
        finally:
            worker.close()
    assert runs["on_demand"] == runs["every_step"]
    assert len({r[3] for r in runs["on_demand"]}) == 2
