"""Rollout videos and the wandb evaluation logger, on a real cell (tiny: 2 rollouts of 8 steps, 64 px).

One cell run is shared by the module: ND pick_cube, a blind policy that watches the demo (so
the env's render camera films it, beside the demo), `eval.save_videos=1`, `logger=wandb`
offline, over one worker process (so the frames come back from another process with their
record). The wandb run is read back from its transaction log with wandb's own `Record`
protobuf. A process's first picture costs about 12 s of CPU (the software renderer builds its
pipelines), so the shared run films in the worker alone and the comparison run films nothing.
"""

from __future__ import annotations

import json
import re
import shutil

import imageio.v3 as iio
import numpy as np
import pytest

import roboreel
from roboreel.protocol.records import read_run_file
from roboreel.protocol.videos import FrameRecorder, RunVideos, first_and_last, side_by_side
from roboreel.training.loggers import read_offline_run

SIDE = 64
# A blind policy that watches the video: filmed by the render camera, shown beside its demo.
WATCHER = ("suite=ND", "policy=zero", "policy.model._target_=tests.policies.DemoWatchingPolicy")
TINY = ("eval.rollouts=2", "task.max_episode_steps=8", "eval.progress_bar=false", f"env.camera_width={SIDE}",
        f"env.camera_height={SIDE}", f"demos.synth.width={SIDE}", f"demos.synth.height={SIDE}",
        "demos.synth.cameras=[front]", "demos.synth.depth=false")
DEMO_FRAMES = 40
TIMING = {"seconds", "latency_ms", "executor"}  # what may differ between two runs of the same rollouts


def _comparable(records) -> list[dict]:
    """Records without their timings, and without the commit (another commit may land between two runs)."""
    return [{k: v for k, v in r.__dict__.items() if k not in TIMING} | {"versions": {
        k: v for k, v in r.versions.items() if k != "code_commit"}} for r in sorted(records, key=lambda r: r.rollout)]


def _write_demos(root, ids=(80, 81), frames=DEMO_FRAMES) -> None:
    """Evaluation demos the run finds on disk (none is rendered): frame t a flat colour of its own."""
    from roboreel.demos.writer import DemoWriter

    for demo_id in ids:
        with DemoWriter(root / "human", "pick_cube", "ND", demo_id, cameras=("front",), source="tests") as w:
            for t in range(frames):
                w.add_frame({"front": np.full((SIDE, SIDE, 3), demo_colour(t), np.uint8)})


def demo_colour(t: int) -> tuple[int, int, int]:
    return (6 * t, 128, 250 - 6 * t)


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    """The shared cell run (run 0): its results dir, data root, overrides and success rate."""
    from tests.conftest import _composer

    compose = _composer("config")
    root = tmp_path_factory.mktemp("videos")
    _write_demos(root / "data")
    overrides = (*WATCHER, *TINY, f"data.root={root}/data")
    rate = roboreel.run(compose(*overrides, "eval.save_videos=1", "logger=wandb", "eval.executor=workers",
                                "eval.workers=1", f"results_dir={root}/results"))
    return dict(results=root / "results", overrides=overrides, rate=rate, dir=root / "results/ND/zero/pick_cube",
                compose=compose)


def test_first_rollout_is_filmed_beside_its_demo(cell):
    (video,) = (cell["dir"] / "videos/run0").iterdir()  # save_videos=1: rollout 0 only
    (rec, _) = read_run_file(cell["dir"] / "run0.jsonl")
    assert rec.executor == "workers"  # filmed in the worker process, written by the job
    outcome = "success" if rec.success else rec.failure_reason
    assert video.name == f"rollout00_bank{rec.bank_entry:03d}_{outcome}.mp4"
    assert re.fullmatch(r"rollout00_bank000_(success|timeout)\.mp4", video.name)
    first, last, n = first_and_last(video)
    # The render camera's view, then the demo: each side holds its last frame, so the video
    # lasts as long as the longer (the demo here: both at 30 fps, the rollout 9 frames).
    assert first.shape == (SIDE, 2 * SIDE, 3) and n == max(rec.steps + 1, DEMO_FRAMES) > 1
    for frame, t in ((first, 0), (last, DEMO_FRAMES - 1)):
        assert np.abs(frame[:, SIDE:].astype(int) - demo_colour(t)).mean() < 4  # the demo, through H.264
        assert frame[:, :SIDE].mean() > 20 and frame[:, :SIDE].std() > 5  # the scene, not a flat panel


def test_wandb_run_holds_the_rate_the_video_and_the_records(cell):
    (run_dir,) = (cell["dir"] / "wandb").glob("offline-run-*")  # under the results, not ./wandb
    run = read_offline_run(run_dir)
    assert (run["name"], run["group"], run["job_type"]) == ("ND/zero/pick_cube/run0", "ND/zero/pick_cube", "eval")
    assert run["config"]["eval"]["save_videos"] == 1 and run["config"]["task"]["id"] == "pick_cube"
    summary = run["summary"]
    assert summary["success_rate"] == pytest.approx(cell["rate"]) and summary["rollouts"] == 2
    video = summary["videos/rollout00"]
    assert video["_type"] == "video-file" and video["caption"].startswith("rollout00_bank000_")
    table = summary["records"]
    assert table["_type"] == "table-file" and table["nrows"] == 2
    assert {video["path"], table["path"]} <= set(run["files"])
    logged = json.loads((run_dir / "files" / table["path"]).read_text())
    rows = [dict(zip(logged["columns"], row, strict=True)) for row in logged["data"]]
    records = read_run_file(cell["dir"] / "run0.jsonl")
    assert [(r["rollout"], r["success"], r["action_sha256"]) for r in rows] == [
        (r.rollout, r.success, r.action_sha256) for r in records]


@pytest.fixture(scope="module")
def plain(cell, tmp_path_factory):
    """The same run without videos (save_videos=0, logger=none), serial: its cell folder."""
    results = tmp_path_factory.mktemp("plain")
    roboreel.run(cell["compose"](*cell["overrides"], f"results_dir={results}"))
    return results / "ND/zero/pick_cube"


def test_videos_never_change_a_record_and_logger_none_logs_nothing(cell, plain):
    """Filmed in a worker and logged to wandb, or serial with neither: the same records."""
    assert _comparable(read_run_file(plain / "run0.jsonl")) == _comparable(read_run_file(cell["dir"] / "run0.jsonl"))
    assert sorted(p.name for p in plain.iterdir()) == ["run0.jsonl"]  # no videos/, no wandb/


def test_contact_sheet_covers_every_run_on_disk(cell):
    sheet = cell["dir"] / "videos/contact_sheet.png"
    one = iio.imread(sheet)  # written after run 0: one tile, its first and last frames
    assert one.ndim == 3 and one.shape[2] == 3 and one.shape[0] > 128 and one.shape[1] > 4 * SIDE
    (video,) = (cell["dir"] / "videos/run0").iterdir()
    (cell["dir"] / "videos/run1").mkdir()
    shutil.copy(video, cell["dir"] / "videos/run1/rollout00_bank020_success.mp4")  # as a later run leaves it
    RunVideos(cell["dir"], 1).sheet()  # what the session calls after each run
    two = iio.imread(sheet)
    assert two.shape[0] == one.shape[0] and two.shape[1] > 1.8 * one.shape[1]  # run 0's tile, then run 1's


def test_two_cameras_are_filmed_side_by_side_and_the_demo_plays_in_real_time():
    """The recorder and the video layout on stand-in envs: views in name order, each side holding its last frame."""

    class TwoCameras:
        step = 0

        def views(self, idx):
            return {cam: np.full((len(idx), SIDE, SIDE, 3), value + self.step, np.uint8)
                    for cam, value in (("hand", 100), ("front", 10))}

    envs = TwoCameras()
    recorder = FrameRecorder(envs, save=1, fps=30)
    recorder.start([0, 1], [0, 1])  # rollout 1 is not filmed (save=1)
    for envs.step in range(1, 5):
        recorder.capture([0, 1])
    recorder.finish(0), recorder.finish(1)
    clip = recorder.take(0)
    assert recorder.take(1) is None and recorder.take(0) is None  # handed over once
    assert clip.num_frames == 5 and sorted(clip.frames) == ["front", "hand"]
    demo = np.stack([np.full((SIDE, SIDE // 2, 3), 200 + t, np.uint8) for t in range(4)])  # 4 frames at 10 fps
    video = side_by_side(clip, (demo, 10.0))
    assert video.shape == (12, SIDE, 2 * SIDE + SIDE // 2, 3)  # the demo lasts 0.4 s = 12 frames at 30 fps
    assert list(video[:, 0, 0, 0]) == [10, 11, 12, 13, 14] + [14] * 7  # front first, holding its last frame
    assert list(video[:, 0, SIDE, 0]) == [100, 101, 102, 103, 104] + [104] * 7
    assert list(video[:, 0, -1, 0]) == [200, 200, 201, 201, 201, 202, 202, 202, 203, 203, 203, 203]
    assert side_by_side(clip).shape == (5, SIDE, 2 * SIDE, 3)  # no demo (PD, or a policy that does not watch)


@pytest.mark.slow
def test_a_policy_reading_two_cameras_is_filmed_through_them(cell, tmp_path):
    """Serial, frames from the observation (no render camera): front | hand, no demo (PD); same records."""
    base = ("suite=PD", "suite.setting=clean", "policy=random", "+policy.model.cameras=[front,hand]", *TINY)
    roboreel.run(cell["compose"](*base, "eval.save_videos=2", f"results_dir={tmp_path}/videos"))
    roboreel.run(cell["compose"](*base, f"results_dir={tmp_path}/plain"))
    cell_dir = tmp_path / "videos/PD-clean/random/pick_cube"
    records = sorted(read_run_file(cell_dir / "run0.jsonl"), key=lambda r: r.rollout)
    assert _comparable(records) == _comparable(read_run_file(tmp_path / "plain/PD-clean/random/pick_cube/run0.jsonl"))
    videos = sorted((cell_dir / "videos/run0").iterdir())
    assert [v.name for v in videos] == [f"rollout{r.rollout:02d}_bank{r.bank_entry:03d}_timeout.mp4" for r in records]
    for video, rec in zip(videos, records, strict=True):
        first, _, n = first_and_last(video)
        assert first.shape == (SIDE, 2 * SIDE, 3) and n == rec.steps + 1  # one frame a step, and the start
