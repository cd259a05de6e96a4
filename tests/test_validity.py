"""Numbers a reviewer can trust: entry ownership, demo ablations, the paired test, refusals, criteria."""

from __future__ import annotations

import json
import math

import pandas as pd
import pytest

import roboreel
from roboreel.banks import BankError, entry_index
from roboreel.protocol.cell import run_plan, shuffled_task
from roboreel.protocol.identity import config_hash, run_label
from roboreel.results import aggregate_results
from roboreel.results.compare import compare
from roboreel.results.frame import RecordError
from roboreel.results.stats import cell_stats, paired_test

DEMO = ("policy=zero", "policy.model._target_=tests.policies.DemoEchoPolicy", "eval.rollouts=2",
        "task.max_episode_steps=3", "eval.progress_bar=false", "demos.synth.width=32", "demos.synth.height=32",
        "demos.synth.cameras=[front]", "demos.synth.depth=false")


# ---------------------------------------------------------------- entry ownership
def test_every_run_and_rollout_owns_its_entry():
    owners = {}
    for run in range(4):
        for i in range(25):
            e = entry_index(run, i, rollouts=25, runs=3, bank_size=300)
            assert e not in owners, (run, i, owners.get(e))
            owners[e] = (run, i)
    assert [entry_index(k, i) for k, i in [(0, 0), (0, 19), (1, 0), (2, 19), (3, 0)]] == [0, 19, 20, 59, 60]
    # Beyond 20: from the top down, run 0's first, then run 1's.
    assert [entry_index(0, i, 25, 3, 300) for i in (20, 24)] == [299, 295]
    assert entry_index(1, 20, 25, 3, 300) == 294
    assert entry_index(3, 20, 25, 3, 300) == 284  # run 3 of a 3-run protocol still has its own


def test_regions_that_would_meet_name_the_bank_size_needed():
    with pytest.raises(BankError, match="need a bank of at least 160 entries .* this one holds 100"):
        entry_index(0, 20, rollouts=40, runs=4, bank_size=100)
    with pytest.raises(BankError, match="its size is needed"):
        entry_index(0, 20, rollouts=21)


# ---------------------------------------------------------------- demo ablations
def test_shuffled_plan_shows_every_other_task_in_turn():
    tasks = ["a", "b", "c"]
    plan = run_plan(0, 4, 3, with_demos=True, bank_size=300, task="b", demo="shuffled", tasks=tasks)
    assert [(s.demo_id, s.demo_task) for s in plan] == [(80, "a"), (81, "c"), (82, "a"), (83, "c")]
    assert shuffled_task("a", tasks, 1, 0) == "b"  # run 1 starts 20 further on
    with pytest.raises(ValueError, match="known: paired, shuffled, blank"):
        run_plan(0, 1, 3, True, 300, "a", demo="shufled", tasks=tasks)


def test_shuffled_and_blank_demos_reach_the_policy_and_the_records(compose, tmp_path):
    common = (*DEMO, "eval.rollouts=1", f"data.root={tmp_path}/data", f"results_dir={tmp_path}",
              "benchmark_tasks='pick_cube,push_cube'")
    cfgs = {mode: compose(*common, f"eval.demo={mode}") for mode in ("paired", "shuffled", "blank")}
    assert {m: run_label(c) for m, c in cfgs.items()} == {"paired": "ND", "shuffled": "ND-shuffled", "blank": "ND-blank"}
    assert len({config_hash(c) for c in cfgs.values()}) == 3
    for mode in ("shuffled", "blank"):  # paired is every other demo test's path
        roboreel.run(cfgs[mode])
    (shuffled,) = [json.loads(x) for x in (tmp_path / "ND-shuffled/zero/pick_cube/run0.jsonl").read_text().splitlines()]
    (blank,) = [json.loads(x) for x in (tmp_path / "ND-blank/zero/pick_cube/run0.jsonl").read_text().splitlines()]
    assert (shuffled["demo_task"], shuffled["demo_mode"], shuffled["demo_id"]) == ("push_cube", "shuffled", 80)
    assert shuffled["policy_info"]["demo_task"] == "push_cube" and shuffled["policy_info"]["mean_pixel"] > 0
    assert (blank["demo_task"], blank["demo_mode"], blank["policy_info"]["mean_pixel"]) == (None, "blank", 0.0)
    real = json.loads((tmp_path / "data/human/pick_cube/ND/080/meta.json").read_text())
    assert blank["policy_info"]["num_frames"] == real["num_frames"]  # as long as the paired demo


# ---------------------------------------------------------------- the paired test
def _pairs(a_only: int, b_only: int, both: int = 0, neither: int = 0) -> tuple[pd.DataFrame, pd.DataFrame]:
    a = [True] * a_only + [False] * b_only + [True] * both + [False] * neither
    b = [False] * a_only + [True] * b_only + [True] * both + [False] * neither
    frame = lambda s: pd.DataFrame({"run": [i // 20 for i in range(len(s))], "rollout": [i % 20 for i in range(len(s))],  # noqa: E731
                                    "success": s})
    return frame(a), frame(b)


@pytest.mark.parametrize(("a_only", "b_only", "p"), [
    (7, 1, 9 / 256),            # P(X >= 7), X ~ Bin(8, 1/2) = (C(8,7) + C(8,8)) / 2^8
    (3, 3, 42 / 64),            # (C(6,3) + C(6,4) + C(6,5) + C(6,6)) / 2^6
    (5, 0, 1 / 32),
    (0, 4, 1.0),
    (0, 0, 1.0),                # no discordant pair: no evidence either way
])
def test_exact_paired_test_against_hand_computed_p_values(a_only, b_only, p):
    a, b = _pairs(a_only, b_only, both=10, neither=25)
    test = paired_test(a, b)
    assert (test.a_only, test.b_only, test.n_pairs) == (a_only, b_only, a_only + b_only + 35)
    assert test.p_value == pytest.approx(p, rel=1e-12)


def _write(root, label, policy, task, run, successes, n=20, **extra):
    path = root / label / policy / task / f"run{run}.jsonl"
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = [{"task": task, "suite": label, "policy": policy, "run": run, "rollout": i, "success": bool(successes[i]),
             "family": "reference" if policy == "random" else "implicit", **extra} for i in range(n)]
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))


def test_tables_test_every_learned_cell_against_random_on_the_same_entries(tmp_path):
    for run in range(3):
        _write(tmp_path, "ND", "random", "push_cube", run, [i < 6 for i in range(20)])
        _write(tmp_path, "ND", "good", "push_cube", run, [i < 16 for i in range(20)])
        _write(tmp_path, "ND", "lucky", "push_cube", run, [2 <= i < 9 for i in range(20)])
    frame = aggregate_results(tmp_path, charts=False)["ND"].set_index("policy")
    assert frame.at["good", "above_chance"] and frame.at["good", "p_vs_random"] == pytest.approx(0.5 ** 30)
    # lucky: 3 x (only lucky: 7, 8 -> 3 rollouts; only random: 0, 1 -> 2): p = P(X >= 9 | 15)
    assert not frame.at["lucky", "above_chance"]
    assert frame.at["lucky", "p_vs_random"] == pytest.approx(sum(math.comb(15, k) for k in range(9, 16)) / 2 ** 15)
    assert math.isnan(frame.at["random", "p_vs_random"])
    tex = (tmp_path / "ND" / "table.tex").read_text()
    assert r"^{\S}$" in tex and "Not above the random policy" in tex
    table = compare(tmp_path, "ND/good", "ND/random")
    assert list(table["task"]) == ["push_cube", "pooled"] and table["p_a_greater"].iloc[0] == pytest.approx(0.5 ** 30)


def test_a_learned_cell_not_above_its_own_shuffled_run_is_marked(tmp_path):
    """Each task has its own scene: a row can beat random without watching; its shuffled twin tells."""
    for run in range(3):
        _write(tmp_path, "ND", "random", "push_cube", run, [False] * 20)
        for policy, watched, shuffled in (("watches", 16, 6), ("blind", 12, 12)):
            _write(tmp_path, "ND", policy, "push_cube", run, [i < watched for i in range(20)])
            _write(tmp_path, "ND-shuffled", policy, "push_cube", run, [i < shuffled for i in range(20)], demo_mode="shuffled")
    frame = aggregate_results(tmp_path, charts=False)["ND"].set_index("policy")
    assert frame.at["watches", "above_shuffled"] and frame.at["watches", "p_vs_shuffled"] == pytest.approx(0.5 ** 30)
    assert frame.at["blind", "above_chance"] and frame.at["blind", "above_shuffled"] is False  # no discordant pair
    assert frame.at["blind", "p_vs_shuffled"] == 1.0 and math.isnan(frame.at["random", "p_vs_shuffled"])
    tex = (tmp_path / "ND" / "table.tex").read_text()
    assert tex.count(r"^{\P}$") == 1 and "Not above its own shuffled-demo run" in tex
    csv = pd.read_csv(tmp_path / "ND" / "table.csv")
    assert {"p_vs_shuffled", "above_shuffled"} <= set(csv.columns)


def test_the_marks_follow_a_failed_test_in_an_all_bool_column():
    """Where every row was tested, pandas types the test columns bool and a row hands numpy's bool:
    the LaTeX and the console cells must mark it as they mark Python's False (the \\P was in the
    notes and on no cell)."""
    from roboreel.results.latex import cell_latex
    from roboreel.results.tables import STATUS_EVALUATED, cell_text

    frame = pd.DataFrame({"status": [STATUS_EVALUATED] * 2, "mean": [50.0, 40.0], "sem": [2.0, 1.0],
                          "complete": [True, True], "n_errors": [0, 0], "above_chance": [True, False],
                          "above_shuffled": [False, True]})
    assert frame["above_shuffled"].dtype == bool
    first, second = frame.iloc[0], frame.iloc[1]
    assert cell_latex(first) == r"${50.0 \pm 2.0}^{\P}$" and cell_latex(second) == r"${40.0 \pm 1.0}^{\S}$"
    assert cell_text(first).endswith(" ¶") and cell_text(second).endswith(" §") and "¶" not in cell_text(second)
    untested = frame.astype({"above_chance": object, "above_shuffled": object}).iloc[0].copy()
    untested["above_chance"] = untested["above_shuffled"] = None
    assert cell_latex(untested) == r"$50.0 \pm 2.0$"


# ---------------------------------------------------------------- completeness and refusals
def test_completeness_rules():
    rows = lambda runs: pd.DataFrame([{"run": r, "rollout": i, "success": True} for r, n in runs for i in range(n)])  # noqa: E731
    assert cell_stats(rows([(0, 20), (1, 20), (2, 20)])).complete
    assert cell_stats(rows([(0, 20), (1, 3), (2, 20)])).incomplete == "run 1 has 3 of 20 rollouts"
    assert cell_stats(rows([(0, 20), (1, 20), (3, 20)])).incomplete == "run 2 missing; extra run 3 not averaged"
    extra = cell_stats(rows([(0, 20), (1, 20), (2, 20), (3, 5)]))
    assert not extra.complete and extra.n_rollouts == 60 and sorted(extra.run_rates) == [0, 1, 2]
    assert cell_stats(rows([(0, 2), (1, 2), (2, 2)]), expected_rollouts=2).complete  # a smoke table


@pytest.mark.parametrize(("column", "values", "match"), [
    ("config_hash", ("aaaa", "bbbb"), "different config hashes \\(aaaa, bbbb\\)"),
    ("sim_backend", ("physx_cpu", "physx_cuda"), "different simulation backends"),
])
def test_a_cell_made_of_different_experiments_is_refused(tmp_path, column, values, match):
    for run in range(3):
        _write(tmp_path, "ND", "random", "push_cube", run, [False] * 20, **{column: values[run == 2]})
    with pytest.raises(RecordError, match=match):
        aggregate_results(tmp_path, charts=False)


def test_a_policy_with_no_metadata_is_refused_not_called_implicit(tmp_path):
    path = tmp_path / "ND" / "mystery" / "push_cube" / "run0.jsonl"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"task": "push_cube", "suite": "ND", "policy": "mystery", "run": 0, "rollout": 0,
                                "success": False}) + "\n")
    with pytest.raises(RecordError, match="mystery: no policy metadata says this policy's family"):
        aggregate_results(tmp_path, charts=False)


# ---------------------------------------------------------------- the two criteria
def test_an_unknown_criterion_names_the_known_ones():
    from roboreel.tasks import make_env

    with pytest.raises(ValueError, match="known: paper, strict .*task.criterion=paper"):
        make_env("push_cube", criterion="lenient")


def test_strict_is_in_the_label_and_the_hash(compose):
    paper, strict = compose("task=push_cube"), compose("task=push_cube", "task.criterion=strict")
    assert (run_label(paper), run_label(strict)) == ("ND", "ND-strict")
    assert config_hash(paper) != config_hash(strict)
    pd_strict = compose("suite=PD", "suite.setting=clean", "task.criterion=strict", "eval.demo=blank")
    assert run_label(pd_strict) == "PD-clean-strict-blank"
    from roboreel.results.tables import split_label

    assert split_label("PD-clean-strict-blank") == ("PD-strict-blank", "clean")


def test_strict_success_implies_paper_success_and_a_flailing_arm_never_succeeds():
    import numpy as np

    from roboreel.banks import EvaluationBank, restore
    from roboreel.tasks import make_env

    env = make_env("close_drawer", criterion="strict")
    restore(env, EvaluationBank("close_drawer", False).entry(0))
    rng, paper = np.random.default_rng(0), []
    for _ in range(120):
        _, _, _, _, info = env.step(rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32))
        assert not bool(info["success_strict"]) or bool(info["success_paper"])
        assert bool(info["success"]) == bool(info["success_strict"])
        paper.append(bool(info["success_paper"]))
        assert not bool(info["success_strict"])  # the arm re-targets every step: it never rests
    env.close()


def test_the_toaster_lever_must_be_held_half_a_second():
    import numpy as np
    import torch

    from roboreel.tasks import make_env

    env = make_env("press_toaster", criterion="strict")
    env.reset(seed=0)
    u = env.unwrapped
    u.lever_pressed_frac = lambda: torch.ones(1)  # as if pressed fully from now on
    hold = np.hstack([u.agent.robot.get_qpos()[0, :7].numpy(), 1.0]).astype(np.float32)
    seen = []
    for _ in range(20):
        _, _, _, _, info = env.step(hold)
        seen.append((bool(info["success_paper"]), bool(info["success_strict"])))
    env.close()
    assert u.hold_steps == 15  # 0.5 s at 30 Hz
    assert all(p for p, _ in seen) and [s for _, s in seen].index(True) == 14
