"""The observation check's instrument: the shuffled pool, the shared cube starts, `shown_task_success`."""

from __future__ import annotations

import json

import pytest
import torch
from hydra.core.global_hydra import GlobalHydra
from omegaconf import open_dict

import roboreel
from roboreel.banks import EvaluationBank
from roboreel.protocol.cell import RolloutSpec
from roboreel.protocol.identity import config_hash
from roboreel.protocol.records import read_run_file
from roboreel.protocol.session import RunSession
from roboreel.protocol.visuals import resolve_demo_pool, resolve_visuals
from roboreel.results import aggregate_results, format_table_text
from roboreel.results.frame import RecordError, read_records
from tests.conftest import REPO, _composer

CUBES = ("pick_cube", "push_cube")
SHUFFLED = ("suite=ND", "policy=vid2robot_tiny", "eval.demo=shuffled", "eval.progress_bar=false", "task=pick_cube")


# ---------------------------------------------------------------- the shuffled pool
def fake_checkpoint(folder, tasks) -> str:
    """A checkpoint file holding only what a run reads before it builds anything: signature and tasks."""
    signature = dict(robot_uids="roboreel_panda_lowpoly", camera_size=[64, 64], cameras=["front"], control_freq=30,
                     control_mode="pd_joint_pos")
    path = folder / f"{'+'.join(tasks)}.pt"
    torch.save(dict(model={}, step=0, signature=signature, tasks=list(tasks)), path)
    return str(path)


def planned(compose, tmp_path, *extra: str) -> RunSession:
    """The run session of a shuffled pick_cube run (its plan and record log; nothing run)."""
    session = RunSession(compose(*SHUFFLED, f"results_dir={tmp_path}", *extra))
    session.close()
    return session


def without_pool(cfg):
    """`cfg` as it was before `eval.demo_pool` existed."""
    with open_dict(cfg.eval):
        del cfg.eval["demo_pool"]
    return cfg


def test_the_pool_is_the_checkpoints_training_tasks_and_is_hashed(compose, tmp_path):
    two = fake_checkpoint(tmp_path, ["push_cube", "pick_cube"])
    trained = planned(compose, tmp_path, f"policy.checkpoint={two}")
    assert list(trained.cfg.eval.demo_pool) == ["pick_cube", "push_cube"]
    assert {s.demo_task for s in trained.plan} == {"push_cube"}  # never a task the policy did not see
    named = resolve_visuals(compose(*SHUFFLED, f"policy.checkpoint={two}", "eval.demo_pool=[push_cube,pick_cube]"))
    assert trained.records.config_hash == config_hash(named)  # in the hash, as the same pool named
    suite = resolve_visuals(compose(*SHUFFLED, f"policy.checkpoint={two}"))
    assert trained.records.config_hash != config_hash(without_pool(suite))
    # Paired, the pool shows nothing: the two-task checkpoint's paired run hashes as before the key.
    paired = resolve_demo_pool(resolve_visuals(compose(*SHUFFLED, f"policy.checkpoint={two}", "eval.demo=paired")))
    hashed = config_hash(paired)
    assert paired.eval.demo_pool is None and hashed == config_hash(without_pool(paired))


def test_a_single_task_checkpoint_keeps_the_suites_pool_and_its_hash(compose, tmp_path):
    one = fake_checkpoint(tmp_path, ["pick_cube"])
    single = planned(compose, tmp_path, f"policy.checkpoint={one}", "benchmark_tasks='pick_cube,push_cube,stack_cups'")
    assert single.cfg.eval.demo_pool is None
    assert [s.demo_task for s in single.plan[:3]] == ["push_cube", "stack_cups", "push_cube"]
    before = resolve_visuals(compose(*SHUFFLED, f"policy.checkpoint={one}"))
    assert single.records.config_hash == config_hash(without_pool(before))


def test_a_pool_named_overrides_the_checkpoints(compose, tmp_path):
    two = fake_checkpoint(tmp_path, ["push_cube", "pick_cube"])
    named = planned(compose, tmp_path, f"policy.checkpoint={two}", "eval.demo_pool=[pick_cube,stack_cups]")
    assert {s.demo_task for s in named.plan} == {"stack_cups"}
    assert named.records.config_hash != planned(compose, tmp_path / "b", f"policy.checkpoint={two}").records.config_hash
    with pytest.raises(ValueError, match=r"eval.demo_pool names unknown tasks \['pick_cub'\]; known: bowl_in_plate"):
        planned(compose, tmp_path / "c", "eval.demo_pool=[pick_cub,push_cube]")


@pytest.mark.parametrize("label, task", [("ND", "pick_cube"), ("ND", "push_cube"), ("ND-strict", "pick_cube"),
                                         ("ND-strict", "push_cube")])
def test_a_committed_cell_keeps_its_config_hash(compose, label, task):
    """Resuming a committed cell finds its records' hash: the pool and the cube thresholds added none."""
    record = json.loads((REPO / "results/tables" / label / "oracle" / task / "run0.jsonl").read_text().splitlines()[0])
    strict = ("task.criterion=strict",) if label.endswith("strict") else ()
    cfg = resolve_demo_pool(resolve_visuals(compose("suite=ND", f"task={task}", "policy=oracle", *strict)))
    assert config_hash(cfg) == record["config_hash"]


def test_a_renamed_policy_class_keeps_its_committed_records_hash(compose):
    record = json.loads((REPO / "results/pd/PD-clean/point_policy_tiny/push_cube/run0.jsonl").read_text().splitlines()[0])
    cfg = compose("suite=PD", "suite.setting=clean", "task=push_cube", "policy=point_policy_tiny")
    assert cfg.policy.model._target_ == "baselines.point_policy.policy.TrainedPointPolicy"
    assert config_hash(resolve_demo_pool(resolve_visuals(cfg))) == record["config_hash"]


# ---------------------------------------------------------------- one scene, two tasks
def test_the_cube_banks_start_from_identical_states_where_their_seeds_meet():
    """pick_cube's and push_cube's clean banks, matched by seed (not by index: each oracle filter
    skipped other seeds), hold the same cube, table and robot states to the bit."""
    pick, push = (EvaluationBank(task, distract=False) for task in CUBES)
    push_index = {push.entry(i).seed: i for i in range(len(push))}
    twins = [(i, push_index[pick.entry(i).seed]) for i in range(len(pick)) if pick.entry(i).seed in push_index]
    assert all(i in dict(twins) for i in range(60))  # every entry the check's 3 x 20 pick rollouts start from
    assert sum(j < 60 for _, j in twins) >= 59  # and all but a seed the pick oracle's filter dropped of push's
    for i, j in twins:
        a, b = pick.entry(i).state, push.entry(j).state
        assert a.keys() == b.keys() and all(a[k].tobytes() == b[k].tobytes() for k in a), (i, j)


# ---------------------------------------------------------------- shown_task_success
def oracle_overrides(task: str, results, *extra: str) -> tuple[str, ...]:
    return ("suite=ND", f"task={task}", "policy=oracle", "eval.demo=shuffled", "benchmark_tasks='pick_cube,push_cube'",
            "task.criterion=strict", "eval.rollouts=1", "eval.progress_bar=false", f"results_dir={results}",
            f"data.root={results}/data", *extra)


@pytest.fixture(scope="module")
def shown_the_other(tmp_path_factory):
    """Each cube task's oracle shown the other task's video (one rollout each): the results folder."""
    results = tmp_path_factory.mktemp("shown")
    compose = _composer("config")
    try:
        for task in CUBES:
            roboreel.run(compose(*oracle_overrides(task, results)))
    finally:
        GlobalHydra.instance().clear()
    return results


@pytest.mark.parametrize("task, shown", [("pick_cube", "push_cube"), ("push_cube", "pick_cube")])
def test_an_oracle_shown_the_other_video_does_its_own_task_not_the_shown_one(shown_the_other, task, shown):
    (record,) = read_run_file(shown_the_other / "ND-strict-shuffled" / "oracle" / task / "run0.jsonl")
    assert (record.demo_task, record.demo_mode, record.failure_reason) == (shown, "shuffled", None)
    assert record.success is True and record.shown_task_success is False
    assert not (shown_the_other / "data").exists()  # a policy that watches nothing: no demo rendered


def test_the_table_prints_the_shown_task_rate_beside_the_success_rate(shown_the_other):
    frame = aggregate_results(shown_the_other, labels=["ND-strict-shuffled"], expected_rollouts=1, charts=False)
    table = frame["ND-strict-shuffled"]
    columns = list(table.columns)
    assert columns[columns.index("mean") + 1] == "shown_task_success"
    assert list(table["mean"]) == [100.0, 100.0] and list(table["shown_task_success"]) == [0.0, 0.0]
    header = (shown_the_other / "ND-strict-shuffled/table.csv").read_text().splitlines()[0]
    assert ",mean,shown_task_success,sem," in header
    assert "[shown 0.0]" in format_table_text(table)
    latex = (shown_the_other / "ND-strict-shuffled/table.tex").read_text()
    assert latex.count(r"$\,[0.0]") == 2 and r"[$x$]: $x$\% of the rollouts shown another task's video" in latex


def test_a_table_of_records_without_it_has_no_such_column(tmp_path):
    path = tmp_path / "ND" / "random" / "pick_cube" / "run0.jsonl"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps(dict(task="pick_cube", suite="ND", policy="random", run=0, rollout=0, success=False,
                                    family="reference")) + "\n")
    table = aggregate_results(tmp_path, expected_rollouts=1, charts=False)["ND"]
    assert "shown_task_success" not in table.columns and "[shown" not in format_table_text(table)
    path.write_text(path.read_text().replace('"success": false', '"success": false, "shown_task_success": 1'))
    with pytest.raises(RecordError, match=r"run0.jsonl:1: 'shown_task_success' is 1, not true, false or null"):
        read_records(tmp_path)


def test_the_gpu_envs_judge_the_shown_task_as_the_serial_executor_does(shown_the_other, compose):
    """`GPUEnvs` on one CPU sub-env: the shown task judged as the rollout ends, the serial record's
    verdict; paired, the task's own strict criterion judged from the state is its success."""
    from roboreel.protocol.gpu import GPUEnvs
    from roboreel.protocol.worker import RolloutWorker

    cfg = compose(*oracle_overrides("pick_cube", shown_the_other))
    template = dict(task="pick_cube", suite="ND-strict-shuffled", policy="oracle", config_hash="test")
    worker = RolloutWorker(cfg, template, envs=lambda c, cams: GPUEnvs(c, cams, num_envs=1, sim_backend="physx_cpu"))
    try:
        shuffled, paired = (rec for spec in (RolloutSpec(0, 0, 0, 80, "push_cube", "shuffled"), RolloutSpec(0, 0, 0, 80))
                            for rec in worker.run([spec], refill=False))
    finally:
        worker.close()
    (serial,) = read_run_file(shown_the_other / "ND-strict-shuffled" / "oracle" / "pick_cube" / "run0.jsonl")
    keys = ("success", "shown_task_success", "steps", "action_sha256", "final_state_sha256")
    assert [getattr(shuffled, k) for k in keys] == [getattr(serial, k) for k in keys]
    assert (paired.success, paired.shown_task_success) == (True, True)


@pytest.mark.parametrize("task", CUBES)
def test_each_cube_env_judges_both_cube_tasks_and_no_other(task):
    from roboreel.tasks import make_env

    env = make_env(task)
    try:
        _, info = env.reset(seed=0)
        u = env.unwrapped
        assert set(u.judged_tasks()) == set(CUBES) and u.judged_tasks()[0] == task
        assert [bool(u.judge(t, info)[0]) for t in CUBES] == [False, False]  # the cube rests where it started
        with pytest.raises(KeyError, match=f"{task}'s scene cannot judge 'stack_cups'; it judges {task}, "):
            u.judge("stack_cups", info)
    finally:
        env.close()
