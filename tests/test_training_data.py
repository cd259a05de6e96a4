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
    from roboreel.collect.stats import write_stats

    md = write_stats(standin_data, tmp_path).read_text()
    row = next(line for line in md.splitlines() if line.startswith("| pick_cube | ND |"))
    assert "| 2 |" in row and "| 139 | 14 |" in row and "64x64" in row
