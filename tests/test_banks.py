"""Evaluation banks: slicing, integrity checks, exact replay, oracle re-verification."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from roboreel.banks import BankError, EvaluationBank, restore
from roboreel.banks.bank import DATA_DIR, read_manifest

SHIPPED = sorted(read_manifest())


def test_asking_beyond_the_bank_is_a_clear_error():
    bank = EvaluationBank("pick_cube", False)
    assert len(bank) == 300
    with pytest.raises(BankError, match="holds 300 entries; entry 300"):
        bank.entry(300)


def _copy_bank(tmp_path, key="pick_cube-clean"):
    shutil.copy(DATA_DIR / f"{key}.npz", tmp_path)
    manifest = {key: read_manifest()[key]}
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    return manifest


def test_edited_bank_fails_its_hash(tmp_path):
    _copy_bank(tmp_path)
    with open(tmp_path / "pick_cube-clean.npz", "ab") as fh:
        fh.write(b"\0")
    with pytest.raises(BankError, match="does not match its manifest hash"):
        EvaluationBank("pick_cube", False, data_dir=tmp_path)


def test_bank_for_another_env_version_names_the_rebuild(tmp_path):
    manifest = _copy_bank(tmp_path)
    manifest["pick_cube-clean"]["env_version"] = 0
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(BankError, match="env version 0.*build task=pick_cube distract=false size=300 fresh=true"):
        EvaluationBank("pick_cube", False, data_dir=tmp_path)


def test_distracted_bank_from_another_placement_version_is_stale(tmp_path):
    """Distractor placement has its own version: a bump makes distracted banks stale."""
    from roboreel.tasks.distractors import DISTRACTOR_VERSION

    manifest = _copy_bank(tmp_path, "pick_cube-distract")
    manifest["pick_cube-distract"]["distractor_version"] = DISTRACTOR_VERSION - 1
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(BankError, match=f"placement version {DISTRACTOR_VERSION - 1}.*distract=true size=300 fresh=true"):
        EvaluationBank("pick_cube", True, data_dir=tmp_path)


@pytest.mark.parametrize("key", SHIPPED)
def test_every_shipped_bank_matches_its_manifest(key):
    meta = read_manifest()[key]
    bank = EvaluationBank(meta["task"], meta["distract"])
    assert len(bank) == meta["entries"] == meta["admitted"] <= meta["attempted"]
    seeds = [bank.entry(i).seed for i in range(len(bank))]
    assert len(set(seeds)) == len(seeds) and min(seeds) >= meta["seed_start"]


REPLAY = r"""
import sys, json, numpy as np
from roboreel.banks import EvaluationBank, restore
from roboreel.tasks import make_env
task, distract, index = sys.argv[1], sys.argv[2] == "1", int(sys.argv[3])
actions = np.load(sys.argv[4])
env = make_env(task, distract=distract)
entry = EvaluationBank(task, distract).entry(index)
restore(env, entry)
for a in actions:
    env.step(a)
state = env.unwrapped.get_state_dict()
flat = np.concatenate([t.numpy().ravel() for g in ("actors", "articulations") for t in state[g].values()])
np.save(sys.argv[5], flat)
"""


def test_replay_is_exact_across_processes(tmp_path):
    rng = np.random.default_rng(0)
    low = np.array([-2.9, -1.76, -2.9, -3.07, -2.9, -0.02, -2.9, -1.0])
    high = np.array([2.9, 1.76, 2.9, -0.07, 2.9, 3.75, 2.9, 1.0])
    actions = rng.uniform(low, high, size=(30, 8)).astype(np.float32)
    np.save(tmp_path / "a.npy", actions)
    outs = []
    for k in range(2):
        out = tmp_path / f"s{k}.npy"
        subprocess.run([sys.executable, "-c", REPLAY, "pick_cube", "0", "7", str(tmp_path / "a.npy"), str(out)],
                       check=True, capture_output=True)
        outs.append(np.load(out))
    assert np.array_equal(outs[0], outs[1])


def test_a_robot_built_from_the_kept_urdf_replays_bit_identically(monkeypatch):
    """The Panda built from the builder kept since the first parse (roboreel.tasks.robot.ParsedOnce)
    and one loaded by ManiSkill's own code (re-parsed for this restore) end the oracle's grasp and
    lift in the same state (the fingers' friction comes from the parse), after another entry's
    restore in between."""
    from mani_skill.agents.robots.panda.panda import Panda

    from roboreel.oracles import SOLVERS, PandaPlanner, run_solver
    from roboreel.protocol.simenvs import state_sha256
    from roboreel.tasks import make_env
    from roboreel.tasks.robot import ParsedOnce

    env, bank = make_env("pick_cube"), EvaluationBank("pick_cube", False)
    planner = None

    def solve() -> str:
        nonlocal planner
        restore(env, bank.entry(5))
        planner = planner or PandaPlanner(env.unwrapped)
        assert run_solver(env, SOLVERS.get("pick_cube"), planner)["success"]
        state = state_sha256(env.unwrapped.get_state_dict())
        restore(env, bank.entry(6))
        return state

    kept, agent = solve(), type(env.unwrapped.agent)
    assert issubclass(agent, ParsedOnce) and ParsedOnce._builders, "the parse was not kept"
    with monkeypatch.context() as m:
        m.setattr(agent, "_load_articulation", Panda._load_articulation)
        m.setattr(agent, "_controller_configs", Panda._controller_configs)
        parsed = solve()
    assert solve() == kept == parsed
    env.close()


def test_an_env_built_without_rendering_replays_as_a_rendered_one():
    """Envs with no camera and no video are built without SAPIEN's render system (faster rebuilds):
    the physics must not notice. The same 60 actions from the same entry, rendered and not."""
    from roboreel.protocol.simenvs import state_sha256
    from roboreel.tasks import make_env

    bank, finals = EvaluationBank("bowl_in_plate", True), []
    for render in (True, False):
        env = make_env("bowl_in_plate", distract=True, render=render)
        assert env.unwrapped.scene.can_render() is render
        restore(env, bank.entry(2))
        for a in np.random.default_rng(1).uniform(env.action_space.low, env.action_space.high, (60, 8)):
            env.step(a.astype(np.float32))
        finals.append(state_sha256(env.unwrapped.get_state_dict()))
        env.close()
    assert finals[0] == finals[1]


def test_a_rendered_env_after_an_unrendered_one_in_a_fresh_process():
    """SAPIEN makes its one renderer on the device of whatever needs it first: an unrendered env
    made first must not leave it on a device ManiSkill's rendered envs then refuse. And the robot
    parsed by the unrendered env renders as one parsed by a rendered env (the same image)."""
    code = ("import numpy as np\n"
            "from roboreel.tasks import make_env\n"
            "from roboreel.tasks.robot import ParsedOnce\n"
            "make_env('pick_cube').reset(seed=0)\n"
            "def image():\n"
            "    obs, _ = make_env('pick_cube', cameras=['front'], camera_width=48, camera_height=48).reset(seed=0)\n"
            "    return obs['sensor_data']['front_camera']['rgb'][0].numpy()\n"
            "kept = image()\n"
            "ParsedOnce._builders.clear()\n"
            "print(kept.astype(float).std(), np.array_equal(kept, image()))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    std, same = proc.stdout.split()[-2:]
    assert float(std) > 1.0 and same == "True"  # an image, not a blank; the robot drawn the same


def test_restore_reproduces_the_recorded_state():
    from roboreel.tasks import make_env

    env = make_env("pick_cube")
    entry = EvaluationBank("pick_cube", False).entry(3)
    restore(env, entry)
    state = env.unwrapped.get_state_dict()
    for group in ("actors", "articulations"):
        for name, value in state[group].items():
            # PhysX re-derives the fixed robot root's pose (differences of ~1e-8 m); the
            # replay test above shows the trajectories that follow are bit-identical.
            np.testing.assert_allclose(value[0].numpy(), entry.state[f"{group}/{name}"], atol=1e-6)
    env.close()


def _solve_sample(key: str, which) -> None:
    from roboreel.oracles import SOLVERS, PandaPlanner, run_solver
    from roboreel.tasks import make_env

    meta = read_manifest()[key]
    bank = EvaluationBank(meta["task"], meta["distract"])
    env = make_env(meta["task"], distract=meta["distract"])
    planner = None
    for index in np.linspace(0, len(bank) - 1, 3).astype(int)[which]:
        restore(env, bank.entry(int(index)))
        planner = planner or PandaPlanner(env.unwrapped)
        assert run_solver(env, SOLVERS.get(meta["task"]), planner)["success"], f"{key} entry {index}"
    env.close()


@pytest.mark.parametrize("key", [pytest.param(k, marks=pytest.mark.slow) if k.endswith("distract") else k
                                 for k in SHIPPED])
def test_oracle_solves_one_entry_of_every_shipped_bank(key):
    """One entry a bank, first / middle / last in turn over the banks (the slow test solves all three).
    CI solves the clean banks (every task's oracle); the distracted ones run with the slow tests."""
    k = SHIPPED.index(key) % 3
    _solve_sample(key, slice(k, k + 1))


@pytest.mark.slow
@pytest.mark.parametrize("key", SHIPPED)
def test_oracle_solves_a_sample_of_every_shipped_bank(key):
    _solve_sample(key, slice(None))


def test_an_empty_bank_is_refused_before_anything_is_written(tmp_path):
    from roboreel.banks.build import build_bank

    with pytest.raises(ValueError, match="size=0: a bank holds at least 1 entry"):
        build_bank("push_cube", False, size=0, data_dir=tmp_path / "banks")
    assert not (tmp_path / "banks").exists()


def test_bank_build_resumes_where_it_stopped(tmp_path):
    from roboreel.banks.build import build_bank

    first = build_bank("push_cube", False, size=2, data_dir=tmp_path, log=lambda _m: None)
    digests = [EvaluationBank("push_cube", False, data_dir=tmp_path).entry_sha256(i) for i in range(2)]
    from roboreel.banks.build import attempts_path

    with open(attempts_path(tmp_path, "push_cube-clean"), "a") as fh:  # killed after logging, before recording
        fh.write(f"{first['seed_end'] + 1},admitted,99,1.0,\n")
    second = build_bank("push_cube", False, size=3, data_dir=tmp_path, log=lambda _m: None)
    bank = EvaluationBank("push_cube", False, data_dir=tmp_path)
    assert first["entries"] == 2 and second["entries"] == len(bank) == 3
    # Growing changes the file's hash but not its entries': records on them stay valid.
    assert second["sha256"] != first["sha256"] and [bank.entry_sha256(i) for i in range(2)] == digests
    assert bank.entry_sha256(2) not in digests
    seeds = [bank.entry(i).seed for i in range(3)]
    assert seeds == sorted(set(seeds)) and seeds[0] == first["seed_start"]  # appended, never redone
    # Every attempted seed is logged once, solved or not: the oracle report reads this log.
    import pandas as pd

    log = pd.read_csv(attempts_path(tmp_path, "push_cube-clean"))
    assert log.seed.tolist() == list(range(first["seed_start"], second["seed_end"] + 1))
    assert (log.outcome == "admitted").sum() == 3 and (log.steps[log.outcome == "admitted"] > 0).all()


def test_relog_writes_the_missing_start_of_the_attempts_log_and_checks_the_bank(tmp_path):
    import pandas as pd

    from roboreel.banks.build import attempts_path, build_bank, relog_bank

    build_bank("push_cube", False, size=3, data_dir=tmp_path, log=lambda _m: None)
    path = attempts_path(tmp_path, "push_cube-clean")
    full = pd.read_csv(path, keep_default_na=False)
    full.iloc[2:].to_csv(path, index=False)  # a bank whose log starts late, as six shipped ones did
    out = relog_bank("push_cube", False, data_dir=tmp_path, log=lambda _m: None)
    assert (out["relogged"], out["in_bank"], out["disagree"], out["newly_solved"]) == (2, 2, [], [])
    log = pd.read_csv(path, keep_default_na=False)
    cols = ["seed", "outcome", "steps"]
    assert log[cols].equals(full[cols])  # the same attempts, in seed order, each seed once
    assert log.source.iloc[:2].str.startswith("relog").all() and (log.source.iloc[2:] == "build").all()
