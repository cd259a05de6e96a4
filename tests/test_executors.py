"""The batched contract and the executors on the real simulator: same records whatever runs them.

Worker pools are shared through `roboreel.protocol.pool.shared_pool`, so the tests that
use two workers pay for starting them once.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys

import numpy as np
import pytest

import roboreel
from roboreel.config import build
from roboreel.policies.base import PerEnvPolicy
from roboreel.protocol.cell import RolloutSpec
from roboreel.protocol.executors import ExecutorError
from roboreel.protocol.lock import RunFileLocked
from roboreel.protocol.pool import WorkerDied
from roboreel.protocol.records import RolloutRecord, read_run_file
from roboreel.protocol.rollout import RolloutLoop, chunk_problem
from roboreel.protocol.simenvs import CPUEnvs, build_env
from roboreel.protocol.worker import RolloutWorker
from roboreel.registry import UnknownNameError
from tests.conftest import REPO

FAST = ("suite=PD", "suite.setting=clean", "eval.progress_bar=false")
# What may differ between executors: timings, and the executor's own name.
TIMING = {"seconds", "latency_ms", "executor"}


def _records(path):
    return sorted(read_run_file(path), key=lambda r: r.rollout)


def _comparable(rec: RolloutRecord) -> dict:
    return {k: v for k, v in rec.__dict__.items() if k not in TIMING}


def test_record_round_trip_path_and_schema(tmp_path):
    rec = RolloutRecord(task="pick_cube", suite="ND", policy="oracle", run=2, rollout=5, bank_entry=45,
                        success=True, progress={"lifted": 0.04}, versions={"roboreel": "0.1.0"})
    assert RolloutRecord.from_json(rec.to_json()) == rec
    assert rec.path(tmp_path) == tmp_path / "ND/oracle/pick_cube/run2.jsonl"
    with pytest.raises(ValueError, match="does not define"):
        RolloutRecord.from_dict({**json.loads(rec.to_json()), "sucess": True})
    with pytest.raises(ValueError, match="required fields"):
        RolloutRecord.from_dict({"task": "pick_cube"})


@pytest.mark.parametrize("executor", [pytest.param("workers=1", marks=pytest.mark.slow), "workers=2"])
def test_workers_give_the_serial_records(compose, tmp_path, executor):
    """Random and oracle on two tasks: same actions (hash), records and final states as serial."""
    n = executor.split("=")[1]
    for task in ("pick_cube", "push_cube"):
        for policy, extra in (("random", ("task.max_episode_steps=40",)), ("oracle", ())):
            base = (*FAST, f"task={task}", f"policy={policy}", "eval.rollouts=2", *extra)
            serial_dir, workers_dir = tmp_path / "serial", tmp_path / "workers"
            if not (serial_dir / f"PD-clean/{policy}/{task}/run0.jsonl").exists():
                roboreel.run(compose(*base, f"results_dir={serial_dir}"))
            roboreel.run(compose(*base, f"results_dir={workers_dir}", "eval.executor=workers", f"eval.workers={n}"))
            serial = _records(serial_dir / f"PD-clean/{policy}/{task}/run0.jsonl")
            workers = _records(workers_dir / f"PD-clean/{policy}/{task}/run0.jsonl")
            assert [r.executor for r in workers] == ["workers"] * 2
            assert [_comparable(r) for r in workers] == [_comparable(r) for r in serial]
            assert all(r.action_sha256 and r.final_state_sha256 for r in serial)
            if policy == "oracle":
                assert all(r.success for r in serial)
            (workers_dir / f"PD-clean/{policy}/{task}/run0.jsonl").unlink()


@pytest.fixture(scope="module")
def two_envs():
    """Two CPU pick_cube envs with a 30-step horizon, the bank, and the config they came from."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from roboreel.config import register_configs

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        cfg = hydra_compose("config", overrides=[*FAST, "task.max_episode_steps=30", "eval.rollouts=4"])
    GlobalHydra.instance().clear()
    envs = CPUEnvs([build_env(cfg, ()), build_env(cfg, ())])
    bank = build(cfg.bank, task="pick_cube", distract=False)
    yield envs, bank, cfg
    envs.close()


def _loop(envs, policy, bank, demos: dict, specs):
    from roboreel.policies.base import Episode

    spec = envs.spec("pick_cube", 30)
    policy.setup(spec)

    def episode(s, i):
        return Episode(task="pick_cube", description="", demo=demos[s.rollout], action_space=spec.action_space(),
                       seed=bank.entry(s.bank_entry).seed, info=dict(rollout=s.rollout))

    return dict(RolloutLoop(envs, policy, bank.entry, episode).run(specs))


def test_policy_state_is_per_sub_env(two_envs):
    """Sub-env 0's chunks are bit-identical whatever sub-env 1 is shown; a batch-wide memory is caught."""
    from tests.policies import HistoryPolicy

    envs, bank, _ = two_envs
    specs = [RolloutSpec(0, 0, 0, None), RolloutSpec(0, 1, 1, None)]

    def env0_chunks(policy, demo1):
        outs = _loop(envs, policy, bank, {0: 1.0, 1: demo1}, specs)
        return [c for i, c in policy.log if i == 0], outs[specs[0]]

    for make in (HistoryPolicy,):  # learned baselines add their tiny presets here
        a, out_a = env0_chunks(make(), 2.0)
        b, out_b = env0_chunks(make(), 9.0)
        assert a == b and len(a) == 10  # 30 steps in chunks of 3
        assert out_a.action_sha256 == out_b.action_sha256 and out_a.final_state_sha256 == out_b.final_state_sha256
    leaky_a, _ = env0_chunks(HistoryPolicy(leak=True), 2.0)
    leaky_b, _ = env0_chunks(HistoryPolicy(leak=True), 9.0)
    assert leaky_a != leaky_b  # the check can fail: a shared memory changes sub-env 0's actions


def test_two_sub_env_loop_matches_one_env(two_envs):
    """The batched loop (the gpu executor's, here on CPU sub-envs) gives each rollout what one env gives
    (the one-sub-env loop of the serial and workers executors, `RolloutLoop._run_one`)."""
    from roboreel.policies.reference import RandomPolicy

    envs, bank, _ = two_envs
    specs = [RolloutSpec(0, i, i, None) for i in range(3)]  # 3 rollouts over 2 sub-envs: one is refilled
    batched = _loop(envs, PerEnvPolicy(RandomPolicy()), bank, dict.fromkeys(range(3)), specs)
    one = CPUEnvs([envs.envs[0]])
    single = _loop(one, PerEnvPolicy(RandomPolicy()), bank, dict.fromkeys(range(3)), specs)
    for s in specs:
        assert (batched[s].action_sha256, batched[s].final_state_sha256, batched[s].steps) == (
            single[s].action_sha256, single[s].final_state_sha256, single[s].steps)


def test_chunks_in_any_layout_execute_and_hash_as_plain_float32(two_envs):
    """A chunk that is Fortran-ordered, read-only, float64, a nested list, or the policy's one array
    overwritten for each new chunk executes as the plain float32 chunk: the same final state, and
    an action digest that is the sha256 of the float32 rows executed (30 steps of 7-step chunks:
    the last chunk's 5 unexecuted rows are not in it)."""
    import hashlib

    from roboreel.policies.reference import RandomPolicy

    class Layout(RandomPolicy):
        def __init__(self, form):
            super().__init__(chunk=7)
            self.form, self.buffer = form, None

        def act(self, obs):
            chunk = super().act(obs)
            if self.form == "fortran":
                return np.asfortranarray(chunk)
            if self.form == "readonly":
                chunk.flags.writeable = False
            if self.form == "reused":  # one output array, written over at each call
                if self.buffer is None:
                    self.buffer = chunk
                self.buffer[...] = chunk
                return self.buffer
            return chunk.astype(np.float64) if self.form == "float64" else chunk.tolist() if self.form == "list" else chunk

    envs, bank, _ = two_envs
    specs = [RolloutSpec(0, 0, 0, None), RolloutSpec(0, 1, 1, None)]
    outs = {form: _loop(envs, PerEnvPolicy(Layout(form)), bank, dict.fromkeys(range(2)), specs)
            for form in ("plain", "fortran", "readonly", "float64", "list", "reused")}
    space = envs.spec("pick_cube", 30).action_space()
    for s in specs:
        rng = np.random.default_rng(bank.entry(s.bank_entry).seed)
        rows = np.concatenate([rng.uniform(space.low, space.high, size=(7, 8)).astype(np.float32) for _ in range(5)])
        assert outs["plain"][s].action_sha256 == hashlib.sha256(rows[:30].tobytes()).hexdigest()
    for form, out in outs.items():
        for s in specs:
            assert (out[s].action_sha256, out[s].final_state_sha256, out[s].steps) == (
                outs["plain"][s].action_sha256, outs["plain"][s].final_state_sha256, 30), form


def test_rows_waiting_in_a_queue_are_not_changed_by_the_policy_answering_another_sub_env(two_envs):
    """A batched policy that writes each answer into one array it keeps executes as one answering
    fresh arrays, though sub-env 1's 7-step chunk waits while sub-env 0 asks every 3 steps."""
    from tests.policies import SharedBufferPolicy

    envs, bank, _ = two_envs
    specs = [RolloutSpec(0, i, i, None) for i in range(2)]
    outs = [_loop(envs, SharedBufferPolicy(reuse), bank, dict.fromkeys(range(2)), specs) for reuse in (False, True)]
    for s in specs:
        assert (outs[1][s].action_sha256, outs[1][s].final_state_sha256, outs[1][s].steps) == (
            outs[0][s].action_sha256, outs[0][s].final_state_sha256, 30)


def test_chunk_check_finds_every_non_finite_value_and_no_finite_one():
    big = np.finfo(np.float32).max
    finite = np.full((64, 8), big, np.float32)  # float32's largest, 512 of them: their sum is still finite
    assert chunk_problem(finite, finite.tobytes()) is None
    assert chunk_problem(-finite, (-finite).tobytes()) is None
    for bad in ([np.nan], [np.inf], [-np.inf], [np.inf, -np.inf]):  # inf and -inf together: a NaN sum, still found
        chunk = np.zeros((3, 8), np.float32)
        chunk.flat[[5, 17][: len(bad)]] = bad
        assert "non-finite" in chunk_problem(chunk, chunk.tobytes())
    for shape in ((8,), (2, 7), (0, 8)):
        chunk = np.zeros(shape, np.float32)
        assert "shape" in chunk_problem(chunk, chunk.tobytes())


def test_a_bad_chunk_fails_only_its_rollouts(compose, two_envs, tmp_path):
    from tests.policies import FlakyBatchPolicy, ShortBatchPolicy

    envs, bank, _ = two_envs
    specs = [RolloutSpec(0, i, i, None) for i in range(2)]
    short = _loop(envs, ShortBatchPolicy(), bank, dict.fromkeys(range(2)), specs)
    assert all(o.failure_reason == "policy_error" and "asked for 2" in o.error for o in short.values())
    flaky = _loop(envs, PerEnvPolicy(FlakyBatchPolicy(nan_on=[1])), bank, dict.fromkeys(range(2)), specs)
    assert flaky[specs[1]].failure_reason == "policy_error" and "non-finite" in flaky[specs[1]].error
    assert flaky[specs[0]].failure_reason == "timeout" and flaky[specs[0]].steps == 30
    # Through the runner: the record carries the policy's provenance and the stack's versions.
    cfg = compose(*FAST, "policy=zero", "policy.model._target_=tests.policies.FlakyBatchPolicy",
                  "+policy.model.nan_on=[0]", "eval.rollouts=1", f"results_dir={tmp_path}")
    roboreel.run(cfg)
    (rec,) = read_run_file(tmp_path / "PD-clean/zero/pick_cube/run0.jsonl")
    assert rec.failure_reason == "policy_error" and rec.versions["policy_checkpoint_sha256"] == "0" * 64
    assert {"torch", "lerobot", "transformers"} <= set(rec.versions) and rec.versions["torch"]


@pytest.mark.parametrize("overrides, error, match", [
    (("eval.executor=workers", "eval.workers=0"), ExecutorError, "eval.workers=0.*>= 1"),
    (("eval.executor=gpu", "policy=zero"), RuntimeError, "needs a CUDA device"),
    (("eval.executor=gpu", "policy=oracle"), RuntimeError, "privileged.*serial or eval.executor=workers"),
    (("eval.executor=gpu", "policy=zero", "suite.setting=distract"), RuntimeError, "needs a CUDA device"),
    (("eval.executor=threads",), UnknownNameError, "known executors: gpu, serial, workers"),
])
def test_executor_refusals_say_what_to_use(compose, tmp_path, overrides, error, match):
    import torch

    if "needs a CUDA" in match and torch.cuda.is_available():
        pytest.skip("CUDA is present: the gpu executor runs")
    with pytest.raises(error, match=match):
        roboreel.run(compose(*FAST, *overrides, f"results_dir={tmp_path}"))
    assert not list(tmp_path.glob("**/*.jsonl"))


def test_missing_stand_ins_render_in_as_many_processes_as_there_are_workers(compose):
    from roboreel.protocol.executors import render_jobs

    assert render_jobs(compose(*FAST), 20) == 1
    assert render_jobs(compose(*FAST, "eval.executor=workers", "eval.workers=2"), 20) == 2
    assert render_jobs(compose(*FAST, "eval.executor=workers", "eval.workers=auto"), 1) == 1


def test_a_killed_worker_loses_only_its_rollout(compose, tmp_path):
    flag = tmp_path / "died"
    base = (*FAST, "policy=zero", "policy.model._target_=tests.policies.SuicidalPolicy", "+policy.model.die_on=[2]",
            f"+policy.model.once_flag={flag}", "eval.rollouts=4", "task.max_episode_steps=20",
            "eval.executor=workers", "eval.workers=2", f"results_dir={tmp_path}")
    with pytest.raises(WorkerDied, match=r"rollout 2 \(bank entry 2\).*Re-run"):
        roboreel.run(compose(*base))
    path = tmp_path / "PD-clean/zero/pick_cube/run0.jsonl"
    before = [r.rollout for r in read_run_file(path)]
    assert 2 not in before and len(before) == len(set(before)) >= 1
    assert not path.with_name("run0.jsonl.lock").exists()
    roboreel.run(compose(*base))  # resumes; the flag keeps the policy alive this time
    assert sorted(r.rollout for r in read_run_file(path)) == [0, 1, 2, 3]


def test_a_live_lock_is_refused_and_a_stale_one_taken_over(compose, tmp_path, caplog):
    base = (*FAST, "policy=zero", "eval.rollouts=1", "task.max_episode_steps=5", f"results_dir={tmp_path}")
    lock = tmp_path / "PD-clean/zero/pick_cube/run0.jsonl.lock"
    lock.parent.mkdir(parents=True)
    holder = subprocess.Popen(["sleep", "60"])
    try:
        lock.write_text(json.dumps(dict(host=socket.gethostname(), pid=holder.pid, since="then")))
        with pytest.raises(RunFileLocked, match=f"pid {holder.pid} on {socket.gethostname()}"):
            roboreel.run(compose(*base))
    finally:
        holder.kill()
        holder.wait()
    roboreel.run(compose(*base))  # the holder is dead now: its lock is stale
    assert "taking over the stale lock" in caplog.text and not lock.exists()
    assert len(read_run_file(lock.with_suffix(""))) == 1


def test_two_jobs_on_one_run_file_never_duplicate(tmp_path):
    """Two jobs started together on one run file: one writes it, the other says who holds it and exits non-zero."""
    args = [*FAST, "policy=zero", "policy.model._target_=tests.policies.SlowPolicy", "eval.rollouts=4",
            "task.max_episode_steps=40", f"results_dir={tmp_path}"]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    jobs = [subprocess.Popen([sys.executable, str(REPO / "run.py"), *args], cwd=REPO, env=env, text=True,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE) for _ in range(2)]
    outs = [(p.wait(timeout=300), p.communicate()[1]) for p in jobs]
    assert sorted(code != 0 for code, _ in outs) == [False, True]
    assert any("being written by another job (pid" in err for code, err in outs if code)
    path = tmp_path / "PD-clean/zero/pick_cube/run0.jsonl"
    assert sorted(r.rollout for r in read_run_file(path)) == list(range(4))


@pytest.mark.gpu
@pytest.mark.parametrize("setting", ["clean", "distract"])
def test_gpu_executor_runs_a_run_as_sub_envs(compose, tmp_path, setting):
    """On the distracted bank the 4 sub-scenes hold 1 or 2 distractors each (stand-ins in the rest)."""
    import torch

    if not torch.cuda.is_available():
        pytest.skip("no CUDA device")
    roboreel.run(compose(*FAST, f"suite.setting={setting}", "policy=random", "eval.rollouts=4",
                         "task.max_episode_steps=30", "eval.executor=gpu", f"results_dir={tmp_path}"))
    recs = read_run_file(tmp_path / f"PD-{setting}/random/pick_cube/run0.jsonl")
    assert len(recs) == 4 and all(r.sim_backend == "physx_cuda" and r.num_envs == 4 for r in recs)
    assert all(r.error is None and r.final_state_sha256 for r in recs), [r.error for r in recs]


def test_worker_builds_what_the_config_says(compose, tmp_path):
    cfg = compose(*FAST, "policy=zero", "task.max_episode_steps=7", f"results_dir={tmp_path}")
    worker = RolloutWorker(cfg, dict(task="pick_cube", suite="PD-clean", policy="zero"))
    try:
        assert worker.spec.num_envs == 1 and worker.spec.max_episode_steps == 7 and worker.spec.proprio_dim == 36
        (rec,) = worker.run([RolloutSpec(0, 0, 0, None)])
        assert rec.steps == 7 and rec.failure_reason == "timeout" and rec.num_envs == 1
    finally:
        worker.close()


FIRST_JOB = """
import gc, sys
from tests.conftest import _composer
from roboreel.protocol.cell import RolloutSpec
from roboreel.protocol.worker import RolloutWorker
cfg = _composer("config")("suite=PD", "suite.setting=clean", "policy=zero", "task.max_episode_steps=3")
worker = RolloutWorker(cfg, dict(task="pick_cube", suite="PD-clean", policy="zero"))
(rec,) = worker.run([RolloutSpec(0, 0, 0, None)])
print(len(gc.get_objects()))
"""


def test_a_first_job_leaves_the_collector_little_to_walk():
    """Every exact restore ends in ManiSkill's full gc.collect(), which walks what is not frozen.

    What a process's first job imported after `freeze_gc` (the assets, the code-commit reader
    with pandas and scipy) was about 49,000 objects in that walk, 44 ms a restore; a later job
    of the same process leaves about 600 (the scene's).
    """
    proc = subprocess.run([sys.executable, "-c", FIRST_JOB], cwd=REPO, capture_output=True, text=True, timeout=300,
                          env=dict(os.environ, PYTHONPATH=str(REPO)))
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert int(proc.stdout.split()[-1]) < 5_000


def test_env_provides_declared_observations_and_only_privileged_policies_get_the_env(two_envs):
    from tests.policies import PoseReader

    envs, bank, _ = two_envs
    policy = PerEnvPolicy(PoseReader())
    _loop(envs, policy, bank, dict.fromkeys(range(2)), [RolloutSpec(0, i, i, None) for i in range(2)])
    for copy in policy.copies:
        assert copy.episode.env is None  # not privileged: observations only
        seen = copy.seen[0]
        assert seen["proprio"] == (36,) and seen["keypoints"][1] == 3 and seen["keypoints"][0] >= 5
        assert seen["object_poses"] == {"cube": (7,)}
    assert "images" not in policy.copies[0].seen[0]
