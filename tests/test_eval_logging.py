"""One logger config group for both apps: `logger=none|wandb` in run.py and train.py.

The evaluation side (one wandb run per evaluation run, read back) is tested on a real cell
in tests/test_videos.py; here: the composition, and train.py's entry of the wandb logger.
"""

from __future__ import annotations

import pytest

from roboreel.config import build
from roboreel.training.loggers import JsonlLogger, WandbLogger, read_metrics, read_offline_run


def test_the_same_override_builds_the_same_logger_in_both_apps(compose, compose_train, tmp_path):
    assert type(build(compose().logger, out_dir=str(tmp_path))) is JsonlLogger  # run.py: nothing extra by default
    assert type(build(compose_train().logger, out_dir=str(tmp_path))) is WandbLogger  # train.py's default
    for cfg in (compose("logger=wandb", "policy=zero", "suite=WD"), compose_train("logger=wandb", "suite=WD")):
        logger = build(cfg.logger, out_dir=str(tmp_path))
        assert type(logger) is WandbLogger and logger.mode == "offline" and logger.name.endswith("-WD")


def test_training_steps_still_reach_wandb_and_metrics_jsonl(tmp_path, monkeypatch):
    monkeypatch.setenv("WANDB_MODE", "offline")
    logger = WandbLogger(tmp_path, name="vid2robot_tiny-ND")
    logger.start({"train": {"steps": 2}}, resume_step=0)
    for step in (1, 2):
        logger.log(step, {"loss": 1.0 / step})
    logger.finish()
    assert [r["loss"] for r in read_metrics(tmp_path)] == [1.0, 0.5]
    (run_dir,) = (tmp_path / "wandb").glob("offline-run-*")  # under the run's folder
    run = read_offline_run(run_dir)
    assert run["name"] == "vid2robot_tiny-ND" and run["config"]["train"] == {"steps": 2}
    assert [(h["_step"], h["loss"]) for h in run["history"]] == [(1, 1.0), (2, 0.5)]
    assert run["summary"]["loss"] == 0.5


def test_reading_a_file_that_is_not_a_wandb_log_fails(tmp_path):
    (tmp_path / "run-x.wandb").write_bytes(b"not a wandb log at all")
    with pytest.raises(ValueError, match="not a wandb transaction log"):
        read_offline_run(tmp_path)


def test_a_rerun_evaluation_run_logs_into_the_same_wandb_run(tmp_path, monkeypatch):
    """The session passes a stable id per evaluation run (name + config hash): logging it
    again (a finished job run again) resumes that wandb run instead of starting a second."""
    monkeypatch.setenv("WANDB_MODE", "offline")
    logger = WandbLogger(tmp_path)
    for rate in (50.0, 100.0):
        logger.log_run(config={"eval": {"run": 0}}, records=[], success_rate=rate, videos=[],
                       group="ND/zero/pick_cube", name="ND/zero/pick_cube/run0", run_id="0123456789abcdef")
    # Offline, each init writes offline-run-<second>-<id> (wandb adds -1 when both fall in the
    # same second); syncing them resumes the one run of that id.
    dirs = sorted((tmp_path / "wandb").glob("offline-run-*"))
    assert len(dirs) == 2 and all(d.name.split("-")[3] == "0123456789abcdef" for d in dirs)
    assert read_offline_run(dirs[-1])["summary"]["success_rate"] == 100.0
