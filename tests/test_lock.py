"""The run-file lock across hosts and SLURM requeues, with SLURM's environment faked (no SLURM needed)."""

from __future__ import annotations

import json
import os
import socket
import time

import pytest

from roboreel.protocol import lock as lockmod
from roboreel.protocol.lock import RunFileLock, RunFileLocked
from roboreel.slurm import slurm_identity, slurm_job_state


def _hold(run_file, host="node-a", pid=4242, **slurm):
    """Write the lock another job would hold on `run_file`."""
    holder = dict(host=host, pid=pid, since="then", token="theirs")
    if slurm:
        holder["slurm"] = dict(dict(array_job_id=None, array_task_id=None, restart_count=0), **slurm)
    lock = run_file.with_name(run_file.name + ".lock")
    lock.write_text(json.dumps(holder))
    return lock


def _env(job_id="77", restart=None, array=None):
    env = {"SLURM_JOB_ID": job_id}
    if restart is not None:
        env["SLURM_RESTART_COUNT"] = str(restart)
    if array:
        env["SLURM_ARRAY_JOB_ID"], env["SLURM_ARRAY_TASK_ID"] = array
    return env


@pytest.fixture
def run_file(tmp_path):
    return tmp_path / "run0.jsonl"


@pytest.fixture
def squeue_says(monkeypatch):
    """Make the lock see `state` for every SLURM job (None: no squeue here)."""
    asked = []

    def set_state(state):
        monkeypatch.setattr(lockmod, "slurm_job_state", lambda job_id: asked.append(job_id) or state)
        return asked

    set_state(None)
    return set_state


def test_the_lock_records_the_slurm_job(run_file):
    lock = RunFileLock(run_file, environ=_env("53", restart=2, array=("50", "3")))
    lock.acquire()
    held = json.loads(lock.path.read_text())
    assert held["slurm"] == dict(job_id="53", array_job_id="50", array_task_id="3", restart_count=2)
    assert held["host"] == socket.gethostname() and held["pid"] == os.getpid()
    lock.release()
    assert not lock.path.exists()
    assert slurm_identity({}) is None and slurm_identity(_env("9"))["restart_count"] == 0


def test_a_requeued_job_takes_over_its_earlier_incarnation_on_another_node(run_file, caplog, squeue_says):
    _hold(run_file, host="node-a", job_id="77", restart_count=0)
    lock = RunFileLock(run_file, environ=_env("77", restart=1))
    lock.acquire()
    assert "earlier incarnation of this SLURM job" in caplog.text and "node-a" in caplog.text
    assert json.loads(lock.path.read_text())["slurm"]["restart_count"] == 1
    lock.release()


def test_a_requeued_array_task_is_the_same_job(run_file, caplog, squeue_says):
    _hold(run_file, host="node-a", job_id="53", array_job_id="50", array_task_id="3", restart_count=1)
    RunFileLock(run_file, environ=_env("53", restart=2, array=("50", "3"))).acquire()
    assert "earlier incarnation" in caplog.text


@pytest.mark.parametrize("holder, me", [
    (dict(job_id="77", restart_count=0), _env("77", restart=0)),  # one job's two tasks, both live
    (dict(job_id="77", restart_count=1), _env("77", restart=1)),
    (dict(job_id="50", array_job_id="50", array_task_id="0"), _env("51", restart=1, array=("50", "1"))),
])
def test_the_same_incarnation_or_another_array_task_on_another_host_is_refused(run_file, squeue_says, holder, me):
    _hold(run_file, host="node-a", **holder)
    with pytest.raises(RunFileLocked, match="pid 4242 on node-a, SLURM job"):
        RunFileLock(run_file, environ=me).acquire()


@pytest.mark.parametrize("state, taken", [("COMPLETED", True), ("CANCELLED", True), ("GONE", True),
                                          ("PENDING", True), ("RUNNING", False), ("SUSPENDED", False),
                                          (None, False)])
def test_another_slurm_job_is_stale_only_once_squeue_says_it_no_longer_runs(run_file, caplog, squeue_says,
                                                                            state, taken):
    asked = squeue_says(state)
    lock_path = _hold(run_file, host="node-a", job_id="99")
    lock = RunFileLock(run_file, environ={})  # e.g. re-run from a login node
    if taken:
        lock.acquire()
        assert f"SLURM job 99 is {state}" in caplog.text
        assert json.loads(lock_path.read_text())["token"] == lock.me["token"]
    else:
        with pytest.raises(RunFileLocked, match=f"SLURM job 99 restart 0 .*remove {lock_path}"):
            lock.acquire()
    assert asked == ["99"]


def test_a_lock_from_another_host_without_slurm_is_refused_with_the_command(run_file, squeue_says):
    lock_path = _hold(run_file, host="node-a")
    with pytest.raises(RunFileLocked, match=f"pid 4242 on node-a since then.*remove {lock_path} and re-run"):
        RunFileLock(run_file, environ=_env("77", restart=3)).acquire()


def test_release_leaves_a_lock_another_job_took_over(run_file, caplog):
    lock = RunFileLock(run_file, environ={})
    lock.acquire()
    _hold(run_file, host="node-b", job_id="5")  # judged stale and taken over meanwhile
    lock.release()
    assert lock.path.exists() and "was taken over by another job" in caplog.text


def test_a_takeover_in_progress_is_not_raced(run_file, squeue_says):
    lock_path = _hold(run_file, host="node-a", job_id="77", restart_count=0)
    guard = lock_path.with_name(lock_path.name + ".takeover")
    guard.touch()  # another incarnation is taking it over this instant
    with pytest.raises(RunFileLocked):
        RunFileLock(run_file, environ=_env("77", restart=1)).acquire()
    old = time.time() - 2 * lockmod.TAKEOVER_GUARD_S
    os.utime(guard, (old, old))  # ... or was killed doing so: its guard expires
    RunFileLock(run_file, environ=_env("77", restart=1)).acquire()
    assert not guard.exists()


@pytest.mark.parametrize("script, state", [
    ("echo RUNNING", "RUNNING"),
    ("true", "GONE"),
    ("echo 'slurm_load_jobs error: Invalid job id specified' >&2; exit 1", "GONE"),
    ("echo 'slurm_load_jobs error: Unable to contact slurm controller' >&2; exit 1", None),
])
def test_slurm_job_state_reads_squeue(tmp_path, monkeypatch, script, state):
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "squeue").write_text(f"#!/bin/sh\n{script}\n")
    (bin_dir / "squeue").chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}:{os.environ['PATH']}")
    assert slurm_job_state("99") == state
    monkeypatch.setenv("PATH", str(tmp_path / "nowhere"))
    assert slurm_job_state("99") is None
