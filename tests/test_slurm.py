"""SLURM through submitit: the preset's dry run, a killed sweep that resumes, a real SLURM sweep.

The real-SLURM test needs the one-node cluster of scripts/slurm_local.sh (`make test` starts
it); it skips, saying why, where `sinfo` is absent or the controller does not answer.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from roboreel.protocol.records import read_run_file
from roboreel.slurm import dryrun, main
from tests.conftest import REPO, run_py

FAST = ("suite=PD", "suite.setting=clean", "eval.progress_bar=false")
# Two runs of a slowly-still policy (0.05 s a step): long enough to act on a job mid-run.
SLOW_SWEEP = (*FAST, "task=pick_cube", "policy=zero", "policy.model._target_=tests.policies.SlowPolicy",
              "eval.run=0,1", "eval.runs=2")
PARTITION = os.environ.get("ROBOREEL_SLURM_LOCAL_PARTITION", "debug")  # scripts/slurm_local.sh's


def _sbatch(text: str) -> dict[str, str]:
    """The #SBATCH flags of a script: {'partition': 'gpu', 'requeue': ''}."""
    flags = [line[len("#SBATCH --"):] for line in text.splitlines() if line.startswith("#SBATCH --")]
    return dict((f.split("=", 1) + [""])[:2] for f in flags)


def _wait(condition, timeout: float, what: str):
    deadline = time.time() + timeout
    while not condition():
        assert time.time() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


def _rollouts(path):
    return sorted(r.rollout for r in read_run_file(path))


def test_dryrun_prints_the_array_script_submitit_writes(tmp_path, capsys):
    assert main(["dryrun", "--", "-m", "suite=ND", "policy=oracle", "task=pick_cube",
                 "hydra.launcher.partition=gpu", "hydra.launcher.gres=gpu:1", "hydra.launcher.timeout_min=30",
                 f"hydra.sweep.dir={tmp_path}"]) == 0
    out = capsys.readouterr().out
    flags = _sbatch(out)
    assert flags["partition"] == "gpu" and flags["gres"] == "gpu:1" and flags["time"] == "30"
    assert flags["array"] == "0-2%3" and flags["cpus-per-task"] == "2" and flags["mem"] == "8GB"
    assert "requeue" in flags and flags["job-name"] == "roboreel"
    assert f"{sys.executable} -u -m submitit.core._submit {tmp_path}/.submitit/%j" in out
    assert out.startswith("#!/bin/bash") and "srun --unbuffered" in out
    tasks = [line.split(": ", 1)[1].split() for line in out.splitlines() if line.startswith("#   ")]
    assert [t[:2] for t in tasks] == [["task=pick_cube", f"eval.run={k}"] for k in range(3)]
    assert not (tmp_path / ".submitit").exists()  # nothing written, nothing submitted


def test_dryrun_takes_its_defaults_from_the_environment(monkeypatch):
    monkeypatch.setenv("ROBOREEL_SLURM_PARTITION", "long")
    monkeypatch.setenv("ROBOREEL_SLURM_ACCOUNT", "robots")
    monkeypatch.setenv("ROBOREEL_SLURM_QOS", "high")
    monkeypatch.setenv("ROBOREEL_SLURM_TIMEOUT_MIN", "45")
    monkeypatch.setenv("ROBOREEL_SLURM_ARRAY_PARALLELISM", "4")
    flags = _sbatch(dryrun(["suite=ND", "policy=oracle"]))  # every task x 3 runs: one array of 30
    assert (flags["partition"], flags["account"], flags["qos"], flags["time"]) == ("long", "robots", "high", "45")
    assert flags["array"] == "0-29%4"
    single = _sbatch(dryrun(["suite=ND", "task=pick_cube", "eval.run=1", "hydra.launcher.gpus_per_task=1"]))
    assert "array" not in single and single["gpus-per-task"] == "1"  # one job: no array


def test_dryrun_entry_point():
    proc = subprocess.run([sys.executable, "-m", "roboreel.slurm", "dryrun", "--", "suite=PD", "task=push_cube"],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert _sbatch(proc.stdout)["array"] == "0-5%6"  # 3 runs x the clean and distracted settings


def test_a_killed_submitit_local_sweep_loses_nothing_when_relaunched(tmp_path):
    args = ["-m", *SLOW_SWEEP, "eval.rollouts=3", "task.max_episode_steps=20", "hydra/launcher=submitit_local",
            f"results_dir={tmp_path}", f"hydra.sweep.dir={tmp_path}/multirun"]
    run0, run1 = (tmp_path / f"PD-clean/zero/pick_cube/run{k}.jsonl" for k in (0, 1))
    with open(tmp_path / "first.log", "w") as log:
        first = subprocess.Popen([sys.executable, str(REPO / "run.py"), *args], cwd=REPO, stdout=log, stderr=log)
        _wait(lambda: run0.exists() and len(run0.read_text().splitlines()) >= 1, 180, "run 0's first record")
        os.kill(json.loads(run0.with_name("run0.jsonl.lock").read_text())["pid"], signal.SIGKILL)  # run 0's job
        _wait(lambda: not run1.with_name("run1.jsonl.lock").exists(), 120, "run 1's job to end")
        # The launcher would wait 15 s for the killed job's result before failing: stop it as a user would.
        first.kill()
        first.wait()
    before = run0.read_text()
    assert 1 <= len(before.splitlines()) < 3
    again = run_py(*args)
    assert again.returncode == 0, again.stderr[-3000:]
    assert run0.read_text().startswith(before)  # the killed run kept its records and resumed
    assert _rollouts(run0) == _rollouts(run1) == [0, 1, 2]  # every rollout exactly once
    table = pd.read_csv(tmp_path / "PD/table.csv")
    assert table.complete.tolist() == [True] and table.n_rollouts.tolist() == [6]


@pytest.fixture
def local_slurm():
    """The partition of a reachable SLURM controller (scripts/slurm_local.sh starts one)."""
    if shutil.which("sinfo") is None:
        pytest.skip("no SLURM here (sinfo absent): scripts/slurm_local.sh installs a one-node cluster")
    try:
        info = subprocess.run(["sinfo", "-h", "-p", PARTITION, "-o", "%t"], capture_output=True, text=True,
                              timeout=15)
    except subprocess.TimeoutExpired:
        pytest.skip("the SLURM controller did not answer sinfo within 15 s")
    if info.returncode != 0:
        pytest.skip(f"the SLURM controller is not reachable: {info.stderr.strip()[-300:]}")
    if not info.stdout.strip() or "down" in info.stdout or "drain" in info.stdout:
        pytest.skip(f"SLURM partition {PARTITION!r} has no node up (sinfo: {info.stdout.strip()!r})")
    return PARTITION


def _requeue_now(job_id: str) -> None:
    """Requeue a running SLURM job (its processes are killed) and let it start again at once."""
    subprocess.run(["scontrol", "requeue", job_id], check=True, timeout=30)

    def pending():
        out = subprocess.run(["squeue", "-h", "-j", job_id, "-o", "%T"], capture_output=True, text=True, timeout=30)
        return out.stdout.strip() == "PENDING"

    _wait(pending, 60, f"job {job_id} to be pending again")
    # SLURM holds a requeued job for two minutes (its BeginTime); the test need not wait.
    subprocess.run(["scontrol", "update", f"jobid={job_id}", "StartTime=now"], check=True, timeout=30)


def _slurm_sweep(tmp_path, partition: str, *overrides: str, during=None) -> list[str]:
    """Run `run.py -m <overrides>` through hydra/launcher=slurm and wait for it (and for `during()`,
    called while it runs); returns the arguments. Leaves nothing behind on the cluster."""
    args = ["-m", *overrides, "hydra/launcher=slurm", f"hydra.launcher.partition={partition}",
            "hydra.launcher.cpus_per_task=1", "hydra.launcher.mem_gb=1", f"results_dir={tmp_path}",
            f"hydra.sweep.dir={tmp_path}/multirun"]
    with open(tmp_path / "sweep.log", "w") as log:
        sweep = subprocess.Popen([sys.executable, str(REPO / "run.py"), *args], cwd=REPO, stdout=log, stderr=log)
        try:
            if during is not None:
                during()
            assert sweep.wait(timeout=300) == 0, (tmp_path / "sweep.log").read_text()[-3000:]
        finally:
            if sweep.poll() is None:
                sweep.kill()
                sweep.wait()
            for script in (tmp_path / "multirun/.submitit").glob("*/*_submission.sh"):
                subprocess.run(["scancel", script.name.split("_")[0]], capture_output=True, timeout=30)
    return args


def _table(tmp_path) -> pd.DataFrame:
    return pd.read_csv(tmp_path / "PD/table.csv")


def test_slurm_sweep_runs_each_run_as_an_array_task_and_writes_the_table(local_slurm, tmp_path):
    args = _slurm_sweep(tmp_path, local_slurm, *FAST, "task=pick_cube", "policy=zero", "eval.run=0,1",
                        "eval.runs=2", "eval.rollouts=2", "task.max_episode_steps=5")
    runs = [tmp_path / f"PD-clean/zero/pick_cube/run{k}.jsonl" for k in (0, 1)]
    assert [_rollouts(p) for p in runs] == [[0, 1], [0, 1]]
    assert _table(tmp_path).complete.tolist() == [True] and _table(tmp_path).n_rollouts.tolist() == [4]
    logs = "".join(p.read_text() for p in (tmp_path / "multirun/.submitit").glob("*/*_log.out"))
    assert "job_id=" in logs and "_0, hostname=" in logs and "_1, hostname=" in logs  # two array tasks
    submitted = next((tmp_path / "multirun/.submitit").glob("*/*_submission.sh")).read_text()
    assert dryrun(args[1:]).startswith(submitted)  # the dry run prints exactly what was submitted


@pytest.mark.slow
def test_a_requeued_slurm_job_takes_over_its_lock_and_loses_nothing(local_slurm, tmp_path):
    run0, run1 = (tmp_path / f"PD-clean/zero/pick_cube/run{k}.jsonl" for k in (0, 1))
    seen = {}

    def requeue_run0_mid_run():
        _wait(lambda: run0.exists() and len(run0.read_text().splitlines()) >= 1, 180, "run 0's first record")
        seen["holder"] = json.loads(run0.with_name("run0.jsonl.lock").read_text())
        seen["before"] = run0.read_text()
        _requeue_now(seen["holder"]["slurm"]["job_id"])  # as a preemption would: killed, queued, started again

    _slurm_sweep(tmp_path, local_slurm, *SLOW_SWEEP, "eval.rollouts=4", "task.max_episode_steps=60",
                 during=requeue_run0_mid_run)
    holder, before = seen["holder"], seen["before"]
    assert holder["slurm"]["array_task_id"] == "0" and holder["slurm"]["restart_count"] == 0
    assert 1 <= len(before.splitlines()) < 4 and run0.read_text().startswith(before)
    assert _rollouts(run0) == _rollouts(run1) == [0, 1, 2, 3]  # every rollout exactly once
    logs = "".join(p.read_text() for p in (tmp_path / "multirun/.submitit").glob("*/*_log.*"))
    assert "earlier incarnation of this SLURM job" in logs  # the requeued job took over its own lock
    assert _table(tmp_path).complete.tolist() == [True] and _table(tmp_path).n_rollouts.tolist() == [8]
