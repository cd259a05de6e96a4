"""The runner end to end on the real simulator: records, resume, refusals, errors, sweeps."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time

import pandas as pd
import pytest

import roboreel
from roboreel.banks import BankError
from roboreel.protocol.records import ConfigMismatchError, RolloutRecord
from roboreel.registry import UnknownNameError
from tests.conftest import REPO, run_py

FAST = ("suite=PD", "suite.setting=clean", "eval.progress_bar=false")


def _lines(path):
    return [json.loads(x) for x in path.read_text().splitlines()]


def test_oracle_run_writes_one_record_per_rollout(compose, tmp_path):
    cfg = compose(*FAST, "policy=oracle", "eval.run=1", "eval.rollouts=3", f"results_dir={tmp_path}")
    rate = roboreel.run(cfg)
    recs = _lines(tmp_path / "PD-clean/oracle/pick_cube/run1.jsonl")
    assert [r["bank_entry"] for r in recs] == [20, 21, 22]  # rollout i of run k: entry 20k + i
    assert all(RolloutRecord.from_dict(r).to_json() == json.dumps(r) for r in recs)  # one schema, round trip
    assert all(r["success"] and r["failure_reason"] is None for r in recs)
    assert rate == pytest.approx(100.0)
    assert json.loads((tmp_path / "PD-clean/oracle/policy.json").read_text())["family"] == "reference"


def test_a_policy_that_cannot_attempt_stops_the_job_and_records_nothing_for_it(compose, tmp_path):
    from roboreel.vlm import VLMNotConfiguredError

    cfg = compose(*FAST, "policy=zero", "+policy.model.crash_on=[1]", "eval.rollouts=3",
                  "policy.model._target_=tests.policies.UnconfiguredVLMPolicy", "task.max_episode_steps=5",
                  f"results_dir={tmp_path}")
    with pytest.raises(VLMNotConfiguredError, match="no vlm.base_url"):
        roboreel.run(cfg)
    # Rollout 0 is a result; rollout 1 was never attempted (a rerun with an endpoint runs 1 and 2).
    assert [r["rollout"] for r in _lines(tmp_path / "PD-clean/zero/pick_cube/run0.jsonl")] == [0]


def test_crashing_policy_is_recorded_and_the_run_goes_on(compose, tmp_path):
    cfg = compose(*FAST, "policy=zero", "+policy.model.crash_on=[1]", "eval.rollouts=3",
                  "policy.model._target_=tests.policies.CrashingPolicy", "task.max_episode_steps=20",
                  f"results_dir={tmp_path}")
    roboreel.run(cfg)
    recs = _lines(tmp_path / "PD-clean/zero/pick_cube/run0.jsonl")
    assert [r["failure_reason"] for r in recs] == ["timeout", "policy_error", "timeout"]
    assert "boom: simulated policy crash" in recs[1]["error"]
    assert recs[1]["success"] is False


def test_malformed_actions_are_a_policy_error(compose, tmp_path):
    cfg = compose(*FAST, "policy=zero", "policy.model._target_=tests.policies.BadShapePolicy",
                  "eval.rollouts=1", f"results_dir={tmp_path}")
    roboreel.run(cfg)
    (rec,) = _lines(tmp_path / "PD-clean/zero/pick_cube/run0.jsonl")
    assert rec["failure_reason"] == "policy_error" and "(T, 8)" in rec["error"]


def test_changed_config_is_refused_then_moved_aside(compose, tmp_path):
    base = (*FAST, "policy=zero", "eval.rollouts=1", "task.max_episode_steps=10", f"results_dir={tmp_path}")
    roboreel.run(compose(*base))
    with pytest.raises(ConfigMismatchError, match="overwrite=true"):
        roboreel.run(compose(*base[:-2], "task.max_episode_steps=11", base[-1]))
    roboreel.run(compose(*base[:-2], "task.max_episode_steps=11", base[-1], "overwrite=true"))
    run_dir = tmp_path / "PD-clean/zero/pick_cube"
    assert len(list(run_dir.glob("run0.jsonl.*.bak"))) == 1
    assert _lines(run_dir / "run0.jsonl")[0]["steps"] == 11


def test_same_config_resumes_without_redoing(compose, tmp_path):
    base = (*FAST, "policy=zero", "task.max_episode_steps=10", f"results_dir={tmp_path}")
    roboreel.run(compose(*base, "eval.rollouts=2"))
    path = tmp_path / "PD-clean/zero/pick_cube/run0.jsonl"
    first = path.read_text()
    roboreel.run(compose(*base, "eval.rollouts=3"))  # a longer run extends the shorter one
    text = path.read_text()
    assert text.startswith(first) and len(text.splitlines()) == 3


def test_a_garbage_line_is_named_on_resume_and_its_rollout_runs_again(compose, tmp_path, caplog):
    base = (*FAST, "policy=zero", "task.max_episode_steps=10", f"results_dir={tmp_path}", "eval.rollouts=3")
    roboreel.run(compose(*base))
    path = tmp_path / "PD-clean/zero/pick_cube/run0.jsonl"
    lines = path.read_text().splitlines(keepends=True)
    path.write_text(lines[0] + "{garbage\n" + lines[2])  # rollout 1's record lost to a bad write
    with caplog.at_level("WARNING", logger="roboreel"):
        roboreel.run(compose(*base))
    assert f"{path}:2: skipping a line that is not a record" in caplog.text
    kept = path.read_text().splitlines()
    assert kept[1] == "{garbage" and sorted(json.loads(x)["rollout"] for i, x in enumerate(kept) if i != 1) == [0, 1, 2]


def test_errored_rollouts_run_again_only_when_asked_and_their_records_are_kept(compose, tmp_path):
    """A resumed run keeps an errored rollout (a record like any other); `eval.retry_errors=true`
    runs it again once the cause is gone (the flag file: a server that was down), and keeps the
    errored record beside the run file, where the tables do not read it."""
    from roboreel.results.frame import read_records

    down = tmp_path / "server_down"
    down.touch()
    base = (*FAST, "policy=zero", "policy.model._target_=tests.policies.CrashingPolicy", "+policy.model.crash_on=[1]",
            f"+policy.model.crash_while={down}", "eval.rollouts=3", "task.max_episode_steps=8",
            f"results_dir={tmp_path / 'results'}")
    roboreel.run(compose(*base))
    cell = tmp_path / "results/PD-clean/zero/pick_cube"
    first, raw = _lines(cell / "run0.jsonl"), (cell / "run0.jsonl").read_text().splitlines()
    assert [r["failure_reason"] for r in first] == ["timeout", "policy_error", "timeout"]
    down.unlink()
    roboreel.run(compose(*base))  # resumed: nothing to do, the error stands
    assert _lines(cell / "run0.jsonl") == first
    roboreel.run(compose(*base, "eval.retry_errors=true"))
    again = sorted(_lines(cell / "run0.jsonl"), key=lambda r: r["rollout"])
    assert [r["failure_reason"] for r in again] == ["timeout", "timeout", "timeout"]
    assert (cell / "run0.jsonl").read_text().splitlines()[:2] == [raw[0], raw[2]]  # kept byte for byte
    assert again[1]["config_hash"] == first[1]["config_hash"]
    (aside,) = cell.glob("run0.jsonl.*.errors")
    assert aside.read_text().splitlines() == [raw[1]]
    frame = read_records(tmp_path / "results")
    assert len(frame) == 3 and not frame["failure_reason"].isin(["policy_error"]).any()


@pytest.mark.parametrize("policy, trains", [
    ("vid2robot_tiny", "policy=vid2robot_tiny suite=ND`"), ("uniskill_tiny", "policy=uniskill_tiny suite=ND`"),
    ("vid_pi05_uniform_tiny", "policy=vid_pi05_uniform_tiny suite=ND`"),
    ("point_policy_tiny", "policy=point_policy_tiny suite=ND train.tasks=[<task>]`"),
])
def test_a_missing_checkpoint_stops_the_run_before_any_demo_is_rendered(compose, tmp_path, policy, trains):
    """Told from the config (`Policy.preflight`): a first ED run renders its 20 stand-in demos
    (minutes) before the policy is built, so the checkpoint is looked for first."""
    from roboreel.training.checkpoint import CheckpointError

    with pytest.raises(CheckpointError, match=r"no checkpoint at .*train it with `python train\.py " + re.escape(trains)):
        roboreel.run(compose("suite=ND", "eval.progress_bar=false", f"policy={policy}", "task=pick_cube",
                             "eval.rollouts=1", f"checkpoints_dir={tmp_path / 'none'}", f"data.root={tmp_path / 'data'}",
                             f"results_dir={tmp_path / 'results'}"))
    assert not list(tmp_path.glob("data/**/*.*")) and not list(tmp_path.glob("results/**/*.jsonl"))


def test_an_expected_error_reads_as_one_message_and_a_bug_keeps_its_traceback(tmp_path):
    args = ("-m", "suite=ED", "policy=vid2robot", "task=pick_cube", f"checkpoints_dir={tmp_path / 'none'}",
            f"results_dir={tmp_path / 'results'}")
    done = run_py(*args)
    assert done.returncode == 1 and "Traceback" not in done.stderr, done.stderr
    assert "Error: no checkpoint at " in done.stderr and "train it with `python train.py policy=vid2robot" in done.stderr
    full = run_py(*args, env={"HYDRA_FULL_ERROR": "1"})
    assert full.returncode == 1 and "Traceback" in full.stderr and "CheckpointError" in full.stderr


def test_hydra_entry_tells_an_expected_error_from_a_bug(capsys):
    from roboreel.entry import hydra_entry
    from roboreel.registry import Registry

    def unknown_task():
        Registry("task").get("pick_cub")

    with pytest.raises(SystemExit) as stop:
        hydra_entry(unknown_task)
    assert stop.value.code == 1 and capsys.readouterr().err.startswith("Error: unknown task 'pick_cub'")

    def bug():
        raise ZeroDivisionError("a bug")

    with pytest.raises(ZeroDivisionError):
        hydra_entry(bug)


def _bank_prefix(folder, n, start=0):
    """A copy of the shipped pick_cube-clean bank holding entries start .. start+n-1."""
    import numpy as np

    from roboreel.banks.bank import DATA_DIR, read_manifest, sha256

    folder.mkdir(parents=True, exist_ok=True)
    arrays = dict(np.load(DATA_DIR / "pick_cube-clean.npz"))
    np.savez_compressed(folder / "pick_cube-clean.npz", **{k: v[start:start + n] for k, v in arrays.items()})
    meta = dict(read_manifest()["pick_cube-clean"], entries=n, sha256=sha256(folder / "pick_cube-clean.npz"))
    (folder / "manifest.json").write_text(json.dumps({"pick_cube-clean": meta}))
    return folder


def test_records_stay_valid_when_the_bank_grows_but_not_when_it_is_rebuilt(compose, tmp_path):
    base = (*FAST, "policy=zero", "task.max_episode_steps=5", f"results_dir={tmp_path}")
    roboreel.run(compose(*base, "eval.rollouts=2", f"bank.data_dir={_bank_prefix(tmp_path / 'small', 20)}"))
    path = tmp_path / "PD-clean/zero/pick_cube/run0.jsonl"
    first = path.read_text()
    roboreel.run(compose(*base, "eval.rollouts=3", f"bank.data_dir={_bank_prefix(tmp_path / 'grown', 40)}"))
    assert path.read_text().startswith(first) and len(path.read_text().splitlines()) == 3
    with pytest.raises(ConfigMismatchError, match=r"bank entries \[0, 1, 2\].*rebuilt"):
        roboreel.run(compose(*base, "eval.rollouts=3", f"bank.data_dir={_bank_prefix(tmp_path / 'other', 40, 1)}"))


def test_killed_job_resumes_and_loses_nothing(tmp_path):
    args = [*FAST, "policy=random", "eval.rollouts=6", "task.max_episode_steps=60", f"results_dir={tmp_path}"]
    path = tmp_path / "PD-clean/random/pick_cube/run0.jsonl"
    proc = subprocess.Popen([sys.executable, str(REPO / "run.py"), *args], cwd=REPO,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and (not path.exists() or len(path.read_text().splitlines()) < 2):
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    before = path.read_text().splitlines()
    assert 2 <= len(before) < 6
    done = run_py(*args)
    assert done.returncode == 0, done.stderr[-2000:]
    after = path.read_text().splitlines()
    assert after[: len(before)] == before
    assert sorted(json.loads(x)["rollout"] for x in after) == list(range(6))


def test_missing_bank_names_the_build_command(compose, tmp_path):
    cfg = compose(*FAST, f"bank.data_dir={tmp_path}", f"results_dir={tmp_path}")
    with pytest.raises(BankError, match="python -m roboreel.banks build task=pick_cube distract=false"):
        roboreel.run(cfg)


def test_unknown_task_lists_the_known_ones(compose, tmp_path):
    cfg = compose(*FAST, "task.id=pick_cubes", f"results_dir={tmp_path}")
    with pytest.raises(UnknownNameError, match="known tasks: .*pick_cube"):
        roboreel.run(cfg)


def test_multirun_aggregates_the_table(tmp_path):
    proc = run_py("-m", *FAST, "task=pick_cube", "policy=oracle", "eval.rollouts=2", f"results_dir={tmp_path}",
                  f"hydra.sweep.dir={tmp_path}/multirun")
    assert proc.returncode == 0, proc.stderr[-3000:]
    table = pd.read_csv(tmp_path / "PD/table.csv")
    row = table[(table.policy == "oracle") & (table.task == "pick_cube")].iloc[0]
    assert row.n_runs == 3 and row.n_rollouts == 6 and bool(row.complete)
    assert (tmp_path / "PD/table.tex").read_text().count(r"\pm") >= 1
    assert "PD table" in proc.stdout


@pytest.mark.slow
def test_submitit_local_launcher_runs_each_job_in_its_own_process(tmp_path):
    proc = run_py("-m", *FAST, "task=pick_cube", "policy=zero", "eval.rollouts=1", "task.max_episode_steps=5",
                  "hydra/launcher=submitit_local", f"results_dir={tmp_path}",
                  f"hydra.sweep.dir={tmp_path}/multirun")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert sorted(p.name for p in (tmp_path / "PD-clean/zero/pick_cube").glob("run*.jsonl")) == [
        "run0.jsonl", "run1.jsonl", "run2.jsonl"]
    assert (tmp_path / "PD/table.csv").exists()


def test_pd_sweeps_both_settings_into_one_table(tmp_path):
    proc = run_py("-m", "suite=PD", "task=pick_cube", "policy=zero", "eval.rollouts=1", "task.max_episode_steps=5",
                  "eval.progress_bar=false", f"results_dir={tmp_path}", f"hydra.sweep.dir={tmp_path}/multirun")
    assert proc.returncode == 0, proc.stderr[-3000:]
    recs = [json.loads(x) for p in tmp_path.glob("PD-*/zero/pick_cube/run*.jsonl") for x in p.read_text().splitlines()]
    assert sorted({r["suite"] for r in recs}) == ["PD-clean", "PD-distract"] and len(recs) == 6
    assert all(r["demo_id"] is None and r["demo_stand_in"] is None for r in recs)  # PD shows no video
    table = pd.read_csv(tmp_path / "PD/table.csv")
    assert sorted(table.setting.unique()) == ["clean", "distract"]
    assert r"\multicolumn" in (tmp_path / "PD/table.tex").read_text()


def test_ed_rollouts_are_shown_paired_wd_demos(compose, tmp_path):
    cfg = compose("suite=ED", "policy=zero", "policy.model._target_=tests.policies.DemoWatchingPolicy", "eval.rollouts=2", "eval.run=1", "task.max_episode_steps=5",
                  "eval.progress_bar=false", f"data.root={tmp_path}/data", "demos.synth.width=32",
                  "demos.synth.height=32", f"results_dir={tmp_path}")
    roboreel.run(cfg)
    recs = _lines(tmp_path / "ED/zero/pick_cube/run1.jsonl")
    # Rollout i of run k: bank entry 20k + i of the distracted bank, demo 80 + i of the WD set.
    assert [(r["bank_entry"], r["demo_id"]) for r in recs] == [(20, 80), (21, 81)]
    assert all(r["demo_stand_in"] is True for r in recs)
    assert sorted(p.name for p in (tmp_path / "data/human/pick_cube/WD").iterdir()) == ["080", "081"]
    from roboreel.banks import EvaluationBank

    assert recs[0]["versions"]["bank_sha256"] == EvaluationBank("pick_cube", True).sha256


def test_a_policy_that_ignores_the_video_keeps_the_pairing_but_renders_no_demo(compose, tmp_path):
    cfg = compose("suite=WD", "policy=zero", "eval.rollouts=2", "task.max_episode_steps=5",
                  "eval.progress_bar=false", f"data.root={tmp_path}/data", f"results_dir={tmp_path}")
    roboreel.run(cfg)
    recs = _lines(tmp_path / "WD/zero/pick_cube/run0.jsonl")
    assert [(r["bank_entry"], r["demo_id"], r["demo_stand_in"]) for r in recs] == [(0, 80, None), (1, 81, None)]
    assert not (tmp_path / "data/human").exists()
