"""Cameras rendered only when read (`eval.camera_render=on_demand`) give the records and the frames of
rendering them at every step (`every_step`, ManiSkill's way), on the real simulator and renderer."""

from __future__ import annotations

import pytest

import roboreel
from roboreel.protocol.records import read_run_file
from roboreel.tasks.base import RoboReelEnv
from tests.conftest import eval_overrides

FAST = ("suite=PD", "suite.setting=clean", "eval.progress_bar=false", "eval.rollouts=2", "task.max_episode_steps=24",
        "env.camera_width=32", "env.camera_height=32")
PIXELS = ("policy=zero", "policy.model._target_=tests.policies.PixelChunkPolicy", "+policy.model.chunk=4")
# What may differ between two runs of one cell: timings, and the executor's own name.
TIMING = {"seconds", "latency_ms", "executor"}


def _records(results, label, policy, task="pick_cube"):
    recs = sorted(read_run_file(results / label / policy / task / "run0.jsonl"), key=lambda r: r.rollout)
    return [{k: v for k, v in r.__dict__.items() if k not in TIMING} for r in recs]


@pytest.fixture
def captures(monkeypatch):
    """How many times each env rendered its cameras for an observation (`capture_sensors`)."""
    counts: list[int] = []
    real = RoboReelEnv.capture_sensors

    def counted(self):
        counts.append(id(self))
        return real(self)

    monkeypatch.setattr(RoboReelEnv, "capture_sensors", counted)
    return counts


@pytest.mark.parametrize("executor", ["serial", "workers"])
def test_a_pixel_reading_policy_sees_the_same_frames_and_acts_the_same(compose, tmp_path, executor):
    """Actions made from the pixels, and a digest of every frame the policy was handed (policy_info):
    rendering at decisions only changes neither, serial or in two workers."""
    runs = {}
    for mode in ("every_step", "on_demand"):
        extra = ("eval.executor=workers", "eval.workers=2") if executor == "workers" and mode == "on_demand" else ()
        roboreel.run(compose(*FAST, *PIXELS, f"eval.camera_render={mode}", f"results_dir={tmp_path / mode}", *extra))
        runs[mode] = _records(tmp_path / mode, "PD-clean", "zero")
    assert runs["on_demand"] == runs["every_step"]
    seen = [r["policy_info"]["frames_sha256"] for r in runs["on_demand"]]
    assert len(set(seen)) == 2 and all(r["steps"] == 24 for r in runs["on_demand"])


def test_cameras_are_rendered_at_decisions_only(compose, tmp_path, captures):
    """4-step chunks over a 24-step horizon: six renders a rollout (steps 0, 4, ..., 20), not 24; every_step
    renders at every step and at the restore, through ManiSkill's observation, never through a capture."""
    roboreel.run(compose(*FAST, *PIXELS, f"results_dir={tmp_path / 'lazy'}"))
    assert len(captures) == 2 * 6
    captures.clear()
    roboreel.run(compose(*FAST, *PIXELS, "eval.camera_render=every_step", f"results_dir={tmp_path / 'eager'}"))
    assert captures == []


def test_a_history_policy_reads_the_step_before_each_decision(compose, captures):
    """A policy planning from its last two observations answers 4-step chunks and reads the step before
    each decision (`history_steps=2`): it executes the actions it would if asked every step, queueing the chunk
    itself; the cameras render at 2 of every 4 steps."""
    from roboreel.config import build
    from roboreel.policies.base import Episode
    from roboreel.protocol.cell import RolloutSpec
    from roboreel.protocol.rollout import RolloutLoop
    from roboreel.protocol.simenvs import CPUEnvs, build_env
    from tests.policies import HistoryChunkPolicy

    outcomes = {}
    for mode, inside in (("every_step", True), ("on_demand", False)):
        cfg = compose(*FAST, f"eval.camera_render={mode}")
        bank = build(cfg.bank, task="pick_cube", distract=False)
        envs = CPUEnvs([build_env(cfg, ("front",)), build_env(cfg, ("front",))], ("front",))
        policy = HistoryChunkPolicy(inside=inside)
        spec = envs.spec("pick_cube", 24)
        policy.setup(spec)

        def episode(s, i, spec=spec, bank=bank):
            return Episode(task="pick_cube", description="", demo=None, action_space=spec.action_space(),
                           seed=bank.entry(s.bank_entry).seed)

        specs = [RolloutSpec(0, i, i, None) for i in range(3)]
        try:
            got = dict(RolloutLoop(envs, policy, bank.entry, episode).run(specs))
        finally:
            envs.close()
        outcomes[mode] = [(o.action_sha256, o.final_state_sha256, o.steps) for o in (got[s] for s in specs)]
    assert outcomes["on_demand"] == outcomes["every_step"]
    assert len(captures) == 3 * 12  # per rollout: decisions at 0, 4, ..., 20 and the steps 3, 7, ..., 23


@pytest.mark.parametrize("executor", ["serial", "workers"])
def test_a_learned_camera_checkpoint_acts_the_same_on_demand(compose, tiny_learned, tmp_path, executor):
    """The tiny Vid2Robot and UniSkill (chunks of 8 over a history of 2) trained this session: same records
    with the cameras rendered at every step or when read."""
    name, root, ckpts, _ = tiny_learned
    runs = {}
    for mode in ("every_step", "on_demand"):
        extra = ("eval.executor=workers", "eval.workers=2") if executor == "workers" and mode == "on_demand" else ()
        roboreel.run(compose(*eval_overrides(root, ckpts, tmp_path / mode, policy=name), "eval.rollouts=2",
                             "task.max_episode_steps=20", f"eval.camera_render={mode}", *extra))
        runs[mode] = _records(tmp_path / mode, "ND", name)
    assert runs["on_demand"] == runs["every_step"]
    assert all(r["action_sha256"] and r["steps"] for r in runs["on_demand"])


def test_a_camera_render_typo_is_refused_naming_the_choices(compose, tmp_path):
    with pytest.raises(ValueError, match="on_demand, every_step"):
        roboreel.run(compose(*FAST, *PIXELS, "eval.camera_render=lazy", f"results_dir={tmp_path}"))
    assert not any(tmp_path.rglob("*.jsonl"))
