"""The paired robot data as a user reaches it: ManiSkill's replay, the start-state bank, statistics."""

from __future__ import annotations

import json
import subprocess
import sys

import h5py
import numpy as np

from tests.conftest import REPO


def test_collected_trajectory_replays_with_maniskills_own_tool(standin_data, tmp_path):
    """`python -m roboreel.collect replay` runs mani_skill.trajectory.replay_trajectory on a
    collected HDF5: it used to crash in set_sim_state on the JSON's list-typed env states."""
    episode = standin_data / "robot/pick_cube/ND/episode_000000"
    doc = json.loads((episode / "trajectory.json").read_text())
    assert "reset_to_env_states" not in doc["episodes"][0]["reset_kwargs"]["options"]
    work = tmp_path / "episode"
    work.mkdir()
    for name in ("trajectory.h5", "trajectory.json"):
        (work / name).write_bytes((episode / name).read_bytes())
    proc = subprocess.run([sys.executable, "-m", "roboreel.collect", "replay", str(work / "trajectory.h5"),
                           "--use-env-states", "-o", "none", "--save-traj"],
                          cwd=REPO, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "1/1=100.00%" in proc.stdout + proc.stderr


def test_start_bank_holds_the_training_starts(standin_data, tmp_path):
    from roboreel.banks import EvaluationBank
    from roboreel.training.startbank import write_start_bank

    write_start_bank(standin_data / "robot/pick_cube/ND", tmp_path, n=2)
    bank = EvaluationBank("pick_cube", False, data_dir=tmp_path)
    assert len(bank) == 2
    with h5py.File(standin_data / "robot/pick_cube/ND/episode_000001/trajectory.h5") as f:
        cube = f["traj_0/env_states/actors/cube"][0]
    np.testing.assert_array_equal(bank.entry(1).state["actors/cube"], cube)
    seeds = [json.loads((standin_data / f"robot/pick_cube/ND/episode_00000{i}/meta.json").read_text())["seed"]
             for i in (0, 1)]
    assert [bank.entry(i).seed for i in (0, 1)] == seeds


def test_robot_data_statistics_sit_beside_the_papers(standin_data, tmp_path):
    from roboreel.collect.dataset_stats import write_stats

    md = write_stats(standin_data, tmp_path).read_text()
    row = next(line for line in md.splitlines() if line.startswith("| pick_cube | ND |"))
    assert "| 2 |" in row and "| 139 | 14 |" in row and "64x64" in row


def test_robot_depth_is_recorded_and_a_depth_learner_refuses_data_without_it(standin_data, compose_train, tmp_path):
    """collect(depth=True) writes each camera's depth as the demos do (uint16 mm, one per
    frame); a learner that reads depth is refused depth-less data, naming the collect command."""
    import shutil

    import pytest

    from roboreel.collect.record import read_meta
    from roboreel.training import TrainingDataError
    from roboreel.training.data import TrainingSet
    from tests.conftest import train_overrides

    episode = standin_data / "robot/pick_cube/ND/episode_000000"
    with np.load(episode / "front_depth.npz") as z:
        depth = z["depth"]
    steps = read_meta(episode)["steps"]
    assert read_meta(episode)["depth"] is True and depth.dtype == np.uint16 and depth.shape == (steps + 1, 64, 64)
    assert 300 < np.median(depth) < 3000  # millimetres of a tabletop scene
    cfg = compose_train(*train_overrides(standin_data, tmp_path))
    data = TrainingSet.load(cfg.suite, ["pick_cube"], standin_data, ("front",), (32, 32), demo_ids=[0],
                            depth_cameras=("front",))
    ep = data.data[0].episodes[0]
    assert ep.depth["front"].shape == (steps + 1, 32, 32) and data.data[0].prompt_depth[0].ndim == 3
    root = tmp_path / "nodepth"
    shutil.copytree(standin_data / "robot", root / "robot")
    shutil.copytree(standin_data / "human", root / "human")
    for meta in (root / "robot/pick_cube/ND").glob("episode_*/meta.json"):
        meta.write_text(json.dumps({**json.loads(meta.read_text()), "depth": False}))
    with pytest.raises(TrainingDataError, match="collected without depth.*depth=true"):
        TrainingSet.load(cfg.suite, ["pick_cube"], root, ("front",), (32, 32), demo_ids=[0], depth_cameras=("front",))


def test_training_reads_the_lerobot_export_through_lerobotdataset(standin_data, compose_train, tmp_path, monkeypatch):
    """train.robot_data=lerobot: the export of the collected folder, read through LeRobotDataset
    with delta_timestamps, gives the same episodes (seeds, actions but the final hold, states,
    frames up to the re-encoding) and trains; a missing export names the export command, and
    the leakage guard reads the exported seeds."""
    import pytest

    from roboreel.collect.lerobot_compat import LEROBOT_INSTALL, import_lerobot_dataset
    from roboreel.collect.lerobot_export import export_lerobot
    from roboreel.seeds import TRAIN_SEED_START
    from roboreel.training import LeakageError, TrainingDataError, lerobot_data
    from roboreel.training.data import TrainingSet
    from roboreel.training.loop import Trainer
    from tests.conftest import train_overrides

    try:
        import_lerobot_dataset()
    except ImportError as exc:
        pytest.skip(f"LeRobot, an optional extra, is not installed ({LEROBOT_INSTALL}): {exc}")
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    root = tmp_path / "data"  # the shared stand-in set, plus an export of its robot data
    root.mkdir()
    for part in ("robot", "human"):
        (root / part).symlink_to(standin_data / part)
    cfg = compose_train(*train_overrides(root, tmp_path / "ckpt", "train.robot_data=lerobot", "train.steps=4"))
    load = dict(demo_ids=[0], robot_data="lerobot")
    with pytest.raises(TrainingDataError, match="python -m roboreel.collect export .*lerobot/pick_cube/ND"):
        TrainingSet.load(cfg.suite, ["pick_cube"], root, ("front", "hand"), (32, 32), **load)
    export_lerobot(root / "robot/pick_cube/ND", lerobot_data.lerobot_dir(root, "pick_cube", "ND"), log=None)

    ours = TrainingSet.load(cfg.suite, ["pick_cube"], root, ("front", "hand"), (32, 32), **load)
    collected = TrainingSet.load(cfg.suite, ["pick_cube"], root, ("front", "hand"), (32, 32), demo_ids=[0])
    assert ours.signature == collected.signature
    for got, want in zip(ours.data[0].episodes, collected.data[0].episodes, strict=True):
        assert got.seed == want.seed and got.steps == want.steps - 1
        np.testing.assert_array_equal(got.actions, want.actions[:-1])
        np.testing.assert_array_equal(got.proprio, want.proprio[:-1])
        for cam in ("front", "hand"):
            assert got.frames[cam].shape == want.frames[cam][:-1].shape
            diff = np.abs(got.frames[cam].astype(float) - want.frames[cam][:-1].astype(float)).mean()
            assert diff < 6, f"{cam}: the export's frames differ by {diff:.1f} / 255 on average"

    Trainer(cfg).run()
    assert (tmp_path / "ckpt/vid2robot_tiny/ND/last.pt").is_file()
    monkeypatch.setattr(lerobot_data, "BANK_SEED_START", TRAIN_SEED_START)  # as if exported from bank seeds
    with pytest.raises(LeakageError, match="evaluation bank seed"):
        TrainingSet.load(cfg.suite, ["pick_cube"], root, ("front", "hand"), (16, 16), **load)


def test_idle_steps_are_dropped_and_what_stays_is_the_recording(standin_data):
    """`train.idle_tolerance`: the oracle's holds (arm at its target, gripper unchanged, fingers
    still) leave the training episodes; every step kept is a recorded (state, frames, action)
    triple, the final state stays, and the fingerprint says the data changed."""
    from roboreel.training.data import TaskData, TrainingSet, load_robot_episode, without_idle

    root = standin_data
    ep = load_robot_episode(root / "robot" / "pick_cube" / "ND" / "episode_000000", ("front", "hand"), (64, 64))
    lean = without_idle(ep, 0.003)
    assert 0 < lean.steps < ep.steps  # the planner's stop above the cube and the hold after closing

    def moves(t):  # the definition, written out step by step
        arm = np.abs(ep.actions[t, :7] - ep.proprio[t, :7]).max() >= 0.003
        return arm or ep.actions[t, 7] != ep.actions[max(t - 1, 0), 7] or np.abs(ep.proprio[t, 16:18]).max() >= 0.05

    rows = [t for t in range(ep.steps) if moves(t)]
    assert np.array_equal(lean.actions, ep.actions[rows])
    assert np.array_equal(lean.proprio, ep.proprio[rows + [ep.steps]])
    assert np.array_equal(lean.frames["hand"], ep.frames["hand"][rows + [ep.steps]])
    assert np.array_equal(lean.proprio[-1], ep.proprio[-1]) and len(lean.proprio) == lean.steps + 1
    data = TrainingSet([TaskData("pick_cube", [ep], {0: ep.frames["front"]}, {})])
    assert data.without_idle(None) is data
    assert data.without_idle(0.003).fingerprint != data.fingerprint and len(data.without_idle(0.003)) == lean.steps


def test_task_weights_draw_a_tasks_steps_that_much_more_often():
    """`train.task_weights`: with {pick_cube: 3} pick_cube's steps come three times as often per
    step as push_cube's; a weight for a task not trained on is refused with the tasks it has."""
    import pytest

    from roboreel.training.data import TaskData, TrainingDataError, TrainingSet
    from roboreel.training.episodes import RobotEpisode

    def task(name, steps):
        ep = RobotEpisode(name, 0, np.zeros((steps, 8), np.float32), np.zeros((steps + 1, 36), np.float32),
                          {"front": np.zeros((steps + 1, 4, 4, 3), np.uint8)})
        return TaskData(name, [ep], {0: ep.frames["front"]}, {})

    data = TrainingSet([task("pick_cube", 100), task("push_cube", 300)])
    rng = np.random.default_rng(0)
    assert np.mean(data.draw(rng, 20000)[:, 0] == 0) == pytest.approx(0.25, abs=0.02)  # by steps: 100 of 400
    assert data.weighted(None)._p is None
    weighted = data.weighted({"pick_cube": 3})
    assert np.mean(weighted.draw(rng, 20000)[:, 0] == 0) == pytest.approx(0.5, abs=0.02)  # 300 of 600
    with pytest.raises(TrainingDataError, match=r"training tasks \['pick_cube', 'push_cube'\] \(unknown: \['stack'\]\)"):
        TrainingSet([task("pick_cube", 10), task("push_cube", 10)]).weighted({"stack": 2})


def test_task_weights_are_one_override(compose_train):
    assert compose_train("policy=vid2robot_cpu").train.task_weights is None
    assert compose_train("policy=vid2robot_cpu", "train.task_weights={pick_cube:2}").train.task_weights == {"pick_cube": 2}
