"""Paired robot data end to end: oracle trajectories recorded, checked, exported to LeRobot."""

from __future__ import annotations

import json
import os
import sys

import h5py
import numpy as np
import pytest

from roboreel.collect import CAMERAS, collect, default_out_dir
from roboreel.collect.__main__ import COLLECT_KEYS, EXPORT_KEYS, parse_options
from roboreel.collect.lerobot_compat import LEROBOT_INSTALL, import_lerobot_dataset, video_backend
from roboreel.collect.lerobot_export import export_lerobot, task_description
from roboreel.collect.record import DISTRACT_SEED_OFFSET, REJECTED, episode_dirs, read_meta
from roboreel.oracles import SOLVERS, OracleFailure
from roboreel.seeds import TRAIN_SEED_START
from roboreel.tasks.proprio import PROPRIO_LAYOUT

TASK = "pick_cube"
SIZE = 64


@pytest.fixture(scope="module")
def collected(tmp_path_factory):
    """Two clean trajectories (the first seed's oracle is made to fail) and one distracted."""
    root = tmp_path_factory.mktemp("robot")
    lines: list[str] = []
    solver, calls = SOLVERS.get(TASK), []

    def failing_once(env, planner):
        calls.append(1)
        if len(calls) == 1:
            raise OracleFailure("injected failure")
        yield from solver(env, planner)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(SOLVERS, "get", lambda name: failing_once)
        collect(TASK, distract=False, n=2, width=SIZE, height=SIZE, out=root / "ND", log=lines.append)
    collect(TASK, distract=True, n=1, width=SIZE, height=SIZE, out=root / "WD", log=lines.append)
    return root / "ND", root / "WD", lines


def test_only_successes_are_kept_on_training_seeds(collected):
    nd, wd, lines = collected
    assert [read_meta(p)["seed"] for p in episode_dirs(nd)] == [TRAIN_SEED_START + 1, TRAIN_SEED_START + 2]
    rejected = [json.loads(line) for line in (nd / REJECTED).read_text().splitlines()]
    assert [r["seed"] for r in rejected] == [TRAIN_SEED_START]
    assert "injected failure" in rejected[0]["reason"]
    (wd_episode,) = episode_dirs(wd)
    assert read_meta(wd_episode)["seed"] == TRAIN_SEED_START + DISTRACT_SEED_OFFSET
    assert read_meta(wd_episode)["distractors"]  # the WD scene really has distractors
    episode_lines = [line for line in lines if "episode_" in line]
    assert len(episode_lines) == 3 and all(line.endswith(" s") for line in episode_lines)


def test_hdf5_holds_actions_states_and_proprio(collected):
    nd, wd, _ = collected
    for episode in episode_dirs(nd) + episode_dirs(wd):
        meta = read_meta(episode)
        with h5py.File(episode / "trajectory.h5", "r") as f:
            traj = f["traj_0"]
            actions, proprio = traj["actions"][:], traj["obs/proprio"][:]
            steps = len(actions)
            assert actions.shape == (steps, 8) and actions.dtype == np.float32 and steps == meta["steps"]
            assert proprio.shape == (steps + 1, 36)
            for group in ("actors", "articulations"):
                for name, states in traj[f"env_states/{group}"].items():
                    assert states.shape[0] == steps + 1, name
            distractors = {f"distractor_{i}" for i in range(len(meta["distractors"]))}
            assert distractors <= set(traj["env_states/actors"])  # their states are recorded too
            assert bool(traj["success"][-1])
            np.testing.assert_array_equal(proprio[:, PROPRIO_LAYOUT["qpos"]], traj["obs/agent/qpos"][:])
            # The state before action t+1 carries action t as its "previous action".
            np.testing.assert_allclose(proprio[1:, PROPRIO_LAYOUT["prev_action"]], actions, atol=1e-6)
            assert "sensor_data" not in traj["obs"]  # the images are in the MP4s only
        info = json.loads((episode / "trajectory.json").read_text())
        assert info["episodes"][0]["reset_kwargs"]["seed"] == meta["seed"]


def test_one_decodable_mp4_per_camera(collected):
    import av

    nd, wd, _ = collected
    for episode in episode_dirs(nd) + episode_dirs(wd):
        steps = read_meta(episode)["steps"]
        for cam in CAMERAS:
            with av.open(str(episode / f"{cam}.mp4")) as container:
                frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
            assert len(frames) in (steps, steps + 1), cam
            assert frames[0].shape == (SIZE, SIZE, 3)
            assert frames[0].std() > 1.0, f"{cam} renders a blank image"


def test_resume_counts_what_is_on_disk_and_drops_stale_episodes(collected):
    nd, _, _ = collected
    stale = nd / ".tmp-episode_000002-killed"
    stale.mkdir()
    (stale / "trajectory.h5").write_bytes(b"half written")
    lines: list[str] = []
    collect(TASK, n=2, width=SIZE, height=SIZE, out=nd, log=lines.append)
    assert not stale.exists() and len(episode_dirs(nd)) == 2
    assert "nothing to do" in lines[-1]
    with pytest.raises(ValueError, match="width=64"):
        collect(TASK, n=3, width=32, height=32, out=nd, log=None)


def test_lerobot_export_loads_in_a_dataloader(collected, tmp_path, monkeypatch):
    import torch

    try:
        dataset_cls = import_lerobot_dataset()
    except ImportError as exc:
        pytest.skip(f"LeRobot, an optional extra, is not installed ({LEROBOT_INSTALL}): {exc}")
    nd, wd, _ = collected
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    export_lerobot(nd, tmp_path / "nd", log=None)
    export_lerobot(wd, tmp_path / "wd", log=None)
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # SVT-AV1's real-time priority is undone
    data = dataset_cls("roboreel/pick_cube-ND", root=tmp_path / "nd", video_backend=video_backend())
    steps = [read_meta(p)["steps"] for p in episode_dirs(nd)]
    assert data.num_episodes == 2 and len(data) == sum(steps) and data.fps == 30
    batch = next(iter(torch.utils.data.DataLoader(data, batch_size=4, shuffle=True)))
    for cam in CAMERAS:
        assert batch[f"observation.images.{cam}"].shape == (4, 3, SIZE, SIZE)
    assert batch["observation.state"].shape == (4, 36) and batch["action"].shape == (4, 8)
    assert batch["task"][0] == task_description(TASK)
    with h5py.File(episode_dirs(nd)[0] / "trajectory.h5", "r") as f:
        np.testing.assert_array_equal(data[0]["observation.state"].numpy(), f["traj_0/obs/proprio"][0])
        np.testing.assert_array_equal(data[0]["action"].numpy(), f["traj_0/actions"][0])
    wd_data = dataset_cls("roboreel/pick_cube-WD", root=tmp_path / "wd", video_backend=video_backend())
    assert wd_data.num_episodes == 1
    export_lerobot(nd, tmp_path / "first", max_episodes=1, log=None)  # the first N, in collection order
    first = dataset_cls("roboreel/pick_cube-ND", root=tmp_path / "first", video_backend=video_backend())
    assert first.num_episodes == 1 and len(first) == steps[0]
    np.testing.assert_array_equal(first[0]["observation.state"].numpy(), data[0]["observation.state"].numpy())


def test_export_refuses_an_existing_root(collected, tmp_path):
    nd, _, _ = collected
    with pytest.raises(FileExistsError):
        export_lerobot(nd, tmp_path, log=None)


def test_missing_lerobot_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "lerobot.datasets.lerobot_dataset", None)
    with pytest.raises(ImportError, match=r'pip install -e "\.\[lerobot\]"'):
        import_lerobot_dataset()


def test_default_folder_follows_roboreel_data(monkeypatch, tmp_path):
    monkeypatch.setenv("ROBOREEL_DATA", str(tmp_path))
    assert default_out_dir(TASK, True) == tmp_path / "robot" / TASK / "WD"
    monkeypatch.delenv("ROBOREEL_DATA")
    assert str(default_out_dir(TASK, False)).endswith(".cache/roboreel/data/robot/pick_cube/ND")


def test_cli_options_are_typed_and_checked():
    assert parse_options(["task=pick_cube", "distract=true", "n=3"], COLLECT_KEYS) == \
        dict(task="pick_cube", distract=True, n=3)
    with pytest.raises(SystemExit, match="true or false"):
        parse_options(["distract=yes"], COLLECT_KEYS)
    with pytest.raises(SystemExit, match="bad argument"):
        parse_options(["size=3"], COLLECT_KEYS)
    assert parse_options(["max_episodes=80"], EXPORT_KEYS) == dict(max_episodes=80)


def test_resume_point_goes_past_every_seed_tried(tmp_path):
    from roboreel.collect.record import resume_point

    assert resume_point(tmp_path, distract=True) == (0, 0, TRAIN_SEED_START + DISTRACT_SEED_OFFSET)
    for index, seed in ((0, TRAIN_SEED_START), (3, TRAIN_SEED_START + 4)):  # episodes 1, 2 deleted
        (tmp_path / f"episode_{index:06d}").mkdir()
        (tmp_path / f"episode_{index:06d}" / "meta.json").write_text(json.dumps({"seed": seed}))
    (tmp_path / REJECTED).write_text(json.dumps({"seed": TRAIN_SEED_START + 7, "reason": "x"}) + "\n")
    (tmp_path / ".tmp-episode_000004-inflight").mkdir()
    assert resume_point(tmp_path, distract=False) == (2, 4, TRAIN_SEED_START + 8)
