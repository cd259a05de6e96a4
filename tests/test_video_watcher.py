"""The video watcher: the pixel rule tells pick_cube's video from push_cube's, and the row does what it saw."""

from __future__ import annotations

import json

import numpy as np
import pytest

import roboreel
from baselines.video_watcher.watch import LIFTED, SLID, cube_positions, watch
from roboreel.demos.dataset import BlankDemo, Demo

TASKS = ("pick_cube", "push_cube")
SAW = {"pick_cube": LIFTED, "push_cube": SLID}
CAMERAS = ("egocentric", "front", "left", "right")  # the rig's, as the config reads them
DEMO_IDS = [0, 1, 2, 3, 80]


@pytest.fixture(scope="module")
def cube_videos(tmp_path_factory):
    """Stand-in videos 0-3 and 80 of both cube tasks, 64x64, every rig camera, no depth."""
    from roboreel.demos.synth import synthesize

    root = tmp_path_factory.mktemp("cube_videos")
    for task in TASKS:
        synthesize(root / "human", task, "ND", DEMO_IDS, width=64, height=64, cameras=CAMERAS, depth=False, log=None)
    return root


class FramesOnly:
    """A demo reduced to its pixels: the frames, their count and the cameras, nothing that names the task."""

    def __init__(self, demo: Demo):
        self._demo = demo
        self.num_frames, self.cameras = demo.num_frames, demo.cameras

    def frames(self, camera, indices, size=None):
        return self._demo.frames(camera, indices, size)


def demo(root, task: str, demo_id: int) -> Demo:
    return Demo(root / "human" / task / "ND" / f"{demo_id:03d}")


def test_the_cube_is_where_the_blue_pixels_are_and_nothing_else_is_blue():
    frame = np.full((1, 10, 10, 3), (150, 90, 50), np.uint8)  # wood
    frame[0, :2] = (200, 200, 205)                            # the white robot
    frame[0, 4:8, 2:4] = (60, 100, 170)                       # the cube, as the stand-ins render it
    (x, bottom), = cube_positions(frame)
    assert x == pytest.approx(0.3) and 0.7 < bottom <= 0.8   # its mean column and its bottom edge
    assert np.isnan(cube_positions(np.zeros((1, 10, 10, 3), np.uint8))).all()


@pytest.mark.slow  # the fixture renders 10 stand-ins (about 90 s on 2 cores)
@pytest.mark.parametrize("task", TASKS)
def test_the_pixels_alone_tell_a_lift_from_a_push(cube_videos, task):
    """Every stand-in of each task is seen as what it shows, from a demo that carries only its frames."""
    for demo_id in DEMO_IDS:
        sighting = watch(FramesOnly(demo(cube_videos, task, demo_id)), CAMERAS)
        assert sighting.verdict == SAW[task], (task, demo_id, sighting)


@pytest.mark.slow
def test_a_blank_video_shows_nothing_and_a_missing_camera_says_how_to_render_it(cube_videos):
    blank = BlankDemo(demo(cube_videos, "pick_cube", 80))
    assert watch(blank, CAMERAS).verdict is None
    front_only = FramesOnly(demo(cube_videos, "pick_cube", 80))
    front_only.cameras = ["front"]
    with pytest.raises(ValueError, match=r"demos.synth.cameras including \['left'\]"):
        watch(front_only, ("front", "left"))


def rollout(compose, root, results, task: str, *extra: str) -> dict:
    """The record of one video_watcher rollout on `task` (bank entry 0, video 80 of the pool)."""
    cfg = compose("suite=ND", f"task={task}", "policy=video_watcher", f"data.root={root}", "task.criterion=strict",
                  "demos.synth.width=64", "demos.synth.height=64", f"demos.synth.cameras=[{','.join(CAMERAS)}]",
                  "demos.synth.depth=false", "eval.rollouts=1", f"results_dir={results}", "eval.progress_bar=false",
                  *extra)
    roboreel.run(cfg)
    label = "ND-strict" + ("-shuffled" if "eval.demo=shuffled" in extra else "")
    (line,) = (results / label / "video_watcher" / task / "run0.jsonl").read_text().splitlines()
    return json.loads(line)


@pytest.mark.slow
@pytest.mark.parametrize("task", TASKS)
def test_shown_its_own_task_it_does_it(cube_videos, compose, tmp_path, task):
    record = rollout(compose, cube_videos, tmp_path, task)
    assert record["policy_info"]["saw"] == SAW[task] and record["demo_id"] == 80
    assert record["success"] and record["failure_reason"] is None, record


@pytest.mark.slow
@pytest.mark.parametrize("task, shown", [("pick_cube", "push_cube"), ("push_cube", "pick_cube")])
def test_shown_the_other_tasks_video_it_does_that_one(cube_videos, compose, tmp_path, task, shown):
    """The other task's video steers it from the same start: its own task fails, the shown one is done."""
    record = rollout(compose, cube_videos, tmp_path, task, "eval.demo=shuffled",
                     'benchmark_tasks="pick_cube,push_cube"', "task.max_episode_steps=200")
    assert record["demo_task"] == shown and record["policy_info"]["saw"] == SAW[shown]
    assert not record["success"] and record["failure_reason"] == "timeout", record
    assert record["shown_task_success"] is True, record
