"""Properties every task must have: registration, version pin, clean layouts, distractors."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from roboreel.tasks import TASKS, make_env

# tests/state_hashes/<task>.txt: sha256 (first 16 hex) of the state right after
# reset(seed=0), rounded to 1e-5. If the test fails, the scene or its randomization
# changed: bump the task's ENV_VERSION, rebuild its banks
# (python -m roboreel.banks build task=<id> distract=<..> size=300 fresh=true), then
# write the new value there.
HASH_DIR = Path(__file__).parent / "state_hashes"


def state_hash(env) -> str:
    state = env.unwrapped.get_state_dict()
    parts = [f"{g}/{k}:" + ",".join(f"{x:.5f}" for x in np.round(t[0].numpy(), 5) + 0.0)
             for g in ("actors", "articulations") for k, t in sorted(state[g].items())]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]


def _assert_pinned(pin: Path, got: str, what: str, fix: str) -> None:
    assert pin.exists(), f"write {got!r} to {pin}"
    want = pin.read_text().strip()
    assert got == want, f"{what} is {got!r}, pinned {want!r}: {fix}, then update {pin}"


@pytest.mark.parametrize("task", TASKS.names())
def test_state_after_reset_seed_0_is_pinned(task):
    env = make_env(task)
    env.reset(seed=0)
    got = state_hash(env)
    env.close()
    _assert_pinned(HASH_DIR / f"{task}.txt", got, f"{task}: state after reset(seed=0)",
                   f"bump {TASKS.get(task).__name__}.ENV_VERSION, rebuild its banks")


@pytest.mark.parametrize("task", TASKS.names())
def test_distracted_state_after_reset_is_pinned(task):
    """The distractor placement is versioned apart from the task (DISTRACTOR_VERSION), so a
    change to it invalidates only the distracted banks; this pin makes a forgotten bump fail."""
    from roboreel.tasks.distractors import DISTRACTOR_VERSION

    env = make_env(task, distract=True)
    seed = next(_seeds_with_a_layout(env, start=0, n=1))
    got = f"v{DISTRACTOR_VERSION} seed {seed} {state_hash(env)} {','.join(env.unwrapped.distractor_names)}"
    env.close()
    _assert_pinned(HASH_DIR / f"{task}-distract.txt", got, f"{task}: distracted reset",
                   "bump DISTRACTOR_VERSION in roboreel/tasks/distractors.py (or the task's ENV_VERSION), "
                   "rebuild the distracted banks")


@pytest.mark.parametrize("task", TASKS.names())
def test_task_sheet_docstring(task):
    doc = TASKS.get(task).__module__
    import importlib

    text = importlib.import_module(doc).__doc__ or ""
    for heading in ("**Task description:**", "**Randomizations:**", "**Success conditions:**"):
        assert heading in text, f"{task}: task sheet lacks {heading}"


@pytest.mark.parametrize("task", TASKS.names())
def test_random_actions_step_without_errors_and_layouts_are_clean(task):
    env = make_env(task, max_episode_steps=15)
    for seed in range(5):
        env.reset(seed=seed, options=dict(reconfigure=True))
        feet = env.unwrapped._task_footprints()
        for i in range(len(feet)):
            for j in range(i + 1, len(feet)):
                (a, ra), (b, rb) = feet[i], feet[j]
                assert np.linalg.norm(a - b) >= ra + rb - 1e-6, f"{task} seed {seed}: objects {i} and {j} overlap"
        for _ in range(15):
            _, _, _, _, info = env.step(env.action_space.sample())
        assert "success" in info
    env.close()


@pytest.mark.parametrize("task", TASKS.names())
def test_distractors_keep_clearance_and_override_reproduces_them(task):
    env = make_env(task, distract=True)
    base = env.unwrapped
    for seed in _seeds_with_a_layout(env, start=0, n=4):
        assert 1 <= len(base.distractors) <= 2
        feet = base._task_footprints()
        for d in base.distractors:
            p, r = d.entity.pose.p[0, :2].numpy(), d.spec.footprint_radius
            # 25 cm between centres, and never on a large object's footprint (2 cm gap).
            assert all(np.linalg.norm(p - c) >= max(0.25, rc + r + 0.02) - 1e-6 for c, rc in feet), seed
    names = list(base.distractor_names)
    next(_seeds_with_a_layout(env, start=123, n=1, distractor_names=names))
    assert base.distractor_names == names
    env.close()


def _seeds_with_a_layout(env, start: int, n: int, **options):
    """Reset to the first `n` seeds from `start` on that have a valid layout; yields each seed."""
    from roboreel.tasks.base import LayoutError

    found, seed = 0, start
    while found < n:
        assert seed < start + 50, f"no valid layout in seeds {start}..{seed}"
        try:
            env.reset(seed=seed, options=dict(reconfigure=True, **options))
        except LayoutError:  # skipped by banks, demos and robot data alike
            seed += 1
            continue
        found += 1
        yield seed
        seed += 1


@pytest.mark.parametrize("task", TASKS.names())
def test_distractors_are_seen_by_the_front_camera(task):
    """Rendered, not computed: each distractor covers pixels of the front image (a square
    crop, the narrowest one), so the resting arm and the task objects do not hide it."""
    from roboreel.tasks.base import LayoutError

    env = make_env(task, distract=True, cameras=("front",), camera_width=96, camera_height=96,
                   obs_mode="segmentation")
    base = env.unwrapped
    for seed in range(3):
        try:
            obs, _ = env.reset(seed=1_000_000 + seed, options=dict(reconfigure=True))
        except LayoutError:  # a seed with no valid layout is skipped by every consumer
            continue
        seg = obs["sensor_data"]["front_camera"]["segmentation"][0, ..., 0].numpy()
        for d, name in zip(base.distractors, base.distractor_names, strict=True):
            pixels = int((seg == d.entity.per_scene_id[0].item()).sum())
            assert pixels >= 20, f"{task} seed {seed}: distractor {name} covers {pixels} px of the front image"
    env.close()
