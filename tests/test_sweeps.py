"""The paper's tables as sweeps: their rows, the composition check, keep-going, the float."""

from __future__ import annotations

import json
import shutil

import pandas as pd
import pytest
from omegaconf.errors import InterpolationResolutionError

from tests.conftest import run_py
from tests.test_results_latex import _cell, _write_policy

PAPER_ROWS = ["seedo", "vlm_pi05", "vid_pi05_uniform", "vid_pi05_keyframes", "vid2robot", "uniskill"]


@pytest.mark.parametrize("suite", ["ND", "WD", "ED"])
def test_a_table_sweep_names_the_papers_rows_in_order(compose, suite):
    cfg = compose(f"+sweep={suite}", hydra_config=True)
    assert cfg.suite.name == suite and cfg.eval.rollouts == 20 and cfg.eval.runs == 3
    params = cfg.hydra.sweeper.params
    assert params["policy"].split(",") == [*PAPER_ROWS, "oracle", "random"]
    assert params["eval.run"] == "0,1,2" and len(params["task"].split(",")) == 10
    tiny = compose(f"+sweep={suite}_tiny", hydra_config=True)
    rows = tiny.hydra.sweeper.params["policy"].split(",")
    # Each tiny row is the paper's row, or that row's tiny preset (its defaults chain says so).
    assert [r.removesuffix("_tiny") for r in rows] == [*PAPER_ROWS, "oracle", "random"]
    assert tiny.eval.rollouts == 2 and tiny.suite.name == suite and tiny.hydra.sweeper.max_batch_size == 2


def test_the_tiny_rows_are_tiny_presets(compose):
    for row in compose("+sweep=ND_tiny", hydra_config=True).hydra.sweeper.params["policy"].split(","):
        policy = compose(f"policy={row}").policy
        assert policy.preset in (None, "tiny") and (policy.preset == "tiny") == row.endswith("_tiny")


def test_the_pd_sweep_has_both_settings_and_pointpolicy(compose):
    params = compose("+sweep=PD", hydra_config=True).hydra.sweeper.params
    assert params["policy"] == "point_policy,oracle,random" and params["suite.setting"] == "clean,distract"
    assert compose("+sweep=PD_tiny", hydra_config=True).hydra.sweeper.params["policy"].startswith("point_policy_tiny,")


def test_a_row_without_a_policy_config_fails_at_composition_listing_those_that_exist(compose):
    cfg = compose("+sweep=ND", "sweep.rows=[seedo,rhyme]", hydra_config=True)
    with pytest.raises(InterpolationResolutionError, match="rhyme, which has no conf/policy/<name>.yaml") as err:
        _ = cfg.hydra.sweeper.params["policy"]
    assert "policies that exist: " in str(err.value) and "vid2robot_tiny" in str(err.value)
    proc = run_py("-m", "+sweep=ND", "sweep.rows=[rhyme]", "task=pick_cube")
    assert proc.returncode != 0 and "rhyme, which has no conf/policy" in proc.stderr


def test_a_sweep_over_seeds_keeps_going_past_a_failed_job_and_tables_every_seed(tmp_path):
    """One multirun: a row without checkpoints (its jobs fail) and zero, over training seeds 0 and 42."""
    stale = tmp_path / "ND/zero/pick_cube/run0.failed.json"  # an earlier failure of a job that now runs
    stale.parent.mkdir(parents=True)
    stale.write_text("{}")
    proc = run_py("-m", "+sweep=ND", "sweep.rows=[vid2robot_tiny]", "sweep.references=[zero]", "task=pick_cube",
                  "eval.run=0", "eval.rollouts=1", "task.max_episode_steps=5", "eval.progress_bar=false",
                  "train_seed=0,42", f"checkpoints_dir={tmp_path}/none", f"results_dir={tmp_path}",
                  f"hydra.sweep.dir={tmp_path}/multirun")
    assert proc.returncode == 1, proc.stderr[-3000:]
    assert "2 jobs of the sweep failed" in proc.stderr and "vid2robot_tiny pick_cube run 0: CheckpointError" in proc.stderr
    failure = json.loads((tmp_path / "ND/vid2robot_tiny/pick_cube/run0.failed.json").read_text())
    assert failure["error"].startswith("CheckpointError: no checkpoint at") and "Traceback" in failure["traceback"]
    assert "seed42/last.pt" in json.loads((tmp_path / "seed42/ND/vid2robot_tiny/pick_cube/run0.failed.json").read_text())["error"]
    assert not stale.exists() and (tmp_path / "ND/zero/pick_cube/run0.jsonl").exists()
    assert (tmp_path / "seed42/ND/zero/pick_cube/run0.jsonl").exists() and "ND table (training seed 42)" in proc.stdout
    table = pd.read_csv(tmp_path / "ND/table.csv").set_index("policy")
    assert table.at["vid2robot_tiny", "status"] == "missing" and "python train.py" in table.at["vid2robot_tiny", "not_run"]
    tex = (tmp_path / "ND/table_float.tex").read_text()
    assert r"-- Not run (Vid2Robot (tiny preset); pick\_cube): CheckpointError" in tex
    seeds = pd.read_csv(tmp_path / "seeds/ND/table.csv").set_index("policy")
    assert seeds.at["zero", "seeds"] == "0,42" and seeds.at["zero", "n_seeds"] == 2


def test_a_failure_an_earlier_sweep_left_is_listed_but_fails_only_the_sweep_that_wrote_it(compose, tmp_path, capsys):
    """Re-running one row beside a row that cannot run (no VLM endpoint, say): its standing
    failures stay footnoted and printed, and exit non-zero only from the sweep whose job failed."""
    from roboreel.callbacks import AggregateTables, SweepFailed
    from roboreel.protocol.failures import record_failure

    cfg = compose("+sweep=ND", "eval.rollouts=2", f"results_dir={tmp_path}")
    _write_policy(tmp_path, "ND", "zero", "reference")
    _cell(tmp_path, "ND", "zero", "pick_cube", [0, 0, 0], n=2)
    _write_policy(tmp_path, "ND", "seedo", "explicit")
    old = compose("+sweep=ND", "policy=seedo", "task=bowl_in_plate", "eval.run=1", f"results_dir={tmp_path}")
    record_failure(tmp_path / "ND/seedo/bowl_in_plate/run1.jsonl", old, "ND", RuntimeError("no VLM endpoint"))
    callback = AggregateTables()
    callback.on_multirun_start(cfg)
    callback.on_multirun_end(cfg)  # nothing of this sweep failed
    out = capsys.readouterr().out
    assert "1 cell run of the table failed in an earlier sweep" in out and "ND seedo bowl_in_plate run 1: RuntimeError" in out
    callback.on_multirun_start(cfg)
    record_failure(tmp_path / "ND/seedo/bowl_in_plate/run1.jsonl", old, "ND", RuntimeError("no VLM endpoint"))  # failed again
    with pytest.raises(SweepFailed, match="1 job of the sweep failed"):
        callback.on_multirun_end(cfg)


def test_each_table_is_a_captioned_labelled_float_compiled_where_tex_is(tmp_path):
    from roboreel.results import aggregate_results

    _write_policy(tmp_path, "ED", "vid2robot_tiny", "implicit", display_name="Vid2Robot (tiny preset)")
    _cell(tmp_path, "ED", "vid2robot_tiny", "pick_cube", [1, 2, 0], n=2, preset="tiny", criterion="paper")
    _write_policy(tmp_path, "PD-clean", "point_policy", "pose_defined")
    _cell(tmp_path, "PD-clean", "point_policy", "push_cube", [15, 16, 14])
    aggregate_results(tmp_path, expected_rollouts=2, charts=False, compile_pdf=True)
    ed = (tmp_path / "ED/table_float.tex").read_text()
    assert ed.startswith("% Written by roboreel.results (ED)") and r"\begin{table*}[t]" in ed
    assert r"\input" not in ed and (tmp_path / "ED/table.tex").read_text().strip() in ed  # the tabular, inline
    assert r"\textbf{Experiment results on the ED test suit($\clubsuit$).}" in ed
    assert "trained on all tasks using $80$ human demonstration videos and $100$ robot trajectories" in ed
    assert "over 3 evaluation runs of 2 rollouts" in ed and "Success criterion: paper" in ed
    assert "Vid2Robot (tiny preset): tiny preset" in ed and r"\emph{Smoke table}" in ed
    assert r"\label{tab:no_distraction_training_with_distraction_eval_per_task}" in ed
    assert r"\label{tab:keypoint}" in (tmp_path / "PD/table_float.tex").read_text()
    if shutil.which("pdflatex") is None:
        pytest.skip("pdflatex is not installed: the floats are written, not compiled")
    assert (tmp_path / "ED/table.pdf").read_bytes().startswith(b"%PDF")
    if shutil.which("pdftoppm"):
        assert (tmp_path / "PD/table.png").read_bytes().startswith(b"\x89PNG")


def test_a_training_seed_has_its_own_checkpoint_and_results_folder(compose, tmp_path):
    from roboreel.protocol.identity import config_hash, results_root
    from tests.conftest import _composer

    default, seeded = compose("policy=vid2robot_tiny"), compose("policy=vid2robot_tiny", "train_seed=42")
    assert default.policy.checkpoint == "checkpoints/vid2robot_tiny/ND/last.pt"
    assert seeded.policy.checkpoint == "checkpoints/vid2robot_tiny/ND/seed42/last.pt"
    assert results_root(seeded) == results_root(default) / "seed42"
    assert config_hash(seeded) == config_hash(default)  # the checkpoint's sha256 tells them apart, in every record
    point = compose("policy=point_policy_tiny", "suite=PD", "task=push_cube", "train_seed=7").policy.checkpoint
    assert point == "checkpoints/point_policy_tiny/PD/seed7/push_cube/last.pt"
    train = _composer("train")
    assert train("policy=vid2robot_tiny").train.out_dir == "checkpoints/vid2robot_tiny/ND"
    assert train("policy=vid2robot_tiny", "train.seed=43", "suite=WD").train.out_dir == "checkpoints/vid2robot_tiny/WD/seed43"


def test_the_seed_table_shows_the_spread_over_seeds_beside_the_evaluation_sem(tmp_path):
    from roboreel.results import aggregate_results
    from roboreel.results.training_seeds import write_seed_tables

    for seed, successes in ((0, [10, 12, 14]), (42, [4, 6, 8]), (43, [7, 9, 11])):
        root = tmp_path / (f"seed{seed}" if seed else "")
        _write_policy(root, "ND", "vid2robot", "implicit", display_name="Vid2Robot")
        _cell(root, "ND", "vid2robot", "pick_cube", successes)
        aggregate_results(root, charts=False)
    frame = write_seed_tables(tmp_path, "ND")
    row = frame.set_index("policy").loc["vid2robot"]
    # Cell means 60, 30, 45 (each run SEM 10/sqrt(3) = 5.8): mean 45.0, sd over seeds 15.0.
    assert row["mean"] == pytest.approx(45.0) and row["seed_sd"] == pytest.approx(15.0)
    assert row["sem"] == pytest.approx(5.7735, abs=1e-3) and row["n_seeds"] == 3 and row["seeds"] == "0,42,43"
    tex = (tmp_path / "seeds/ND/table.tex").read_text()
    assert r"$45.0 \pm 5.8\;(\pm 15.0)$" in tex.replace(r"\best{", "").replace("}$", "$")
    assert "Over 3 training seeds (0, 42, 43)" in tex
    assert write_seed_tables(tmp_path / "seed42", "ND") is None  # one seed: no spread to show


@pytest.mark.slow  # the composition test above checks the paths; this one trains twice
def test_train_py_sweeps_training_seeds(standin_data, tmp_path):
    import subprocess
    import sys

    from tests.conftest import REPO, train_overrides

    args = train_overrides(standin_data, tmp_path / "ck", "train.steps=2", "train.seed=42,43",
                           f"hydra.sweep.dir={tmp_path}/multirun")
    proc = subprocess.run([sys.executable, str(REPO / "train.py"), "-m", *args], capture_output=True, text=True,
                          timeout=600, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert sorted(p.parent.name for p in (tmp_path / "ck").rglob("last.pt")) == ["seed42", "seed43"]
    assert "python run.py -m suite=ND policy=vid2robot_tiny train_seed=43" in proc.stdout
