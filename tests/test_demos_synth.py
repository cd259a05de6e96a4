"""The stand-in generator on the real simulator: tiny sets written, read back and checked."""

from __future__ import annotations

import json

import numpy as np
import pytest

from roboreel.demos import (
    DemoDataset,
    keyframe_indices,
    load_calibration,
    uniform_indices,
)
from roboreel.demos import synth as synth_mod
from roboreel.demos.synth import HOLD_FRAMES, synthesize
from roboreel.oracles import OracleFailure
from roboreel.seeds import DEMO_SEED_START

TASK = "pick_cube"
CAMS = ("egocentric", "front", "left", "right")
SIZE = 64
FINGERS = ("panda_leftfinger", "panda_rightfinger")


@pytest.fixture(scope="module")
def nd_set(tmp_path_factory):
    """Demos 80 and 81 of pick_cube ND at 64x64; the oracle is made to fail once (demo 80's
    first seed), so demo 80 comes from the retry seed."""
    root = tmp_path_factory.mktemp("human")
    lines: list[str] = []
    make = synth_mod.make_synth_env
    calls = []

    def failing_once(*args):
        env, planner, solver = make(*args)

        def solve(env, planner):
            calls.append(1)
            if len(calls) == 1:
                raise OracleFailure("injected failure")
            yield from solver(env, planner)

        return env, planner, solve

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(synth_mod, "make_synth_env", failing_once)
        written = synthesize(root, TASK, "ND", [80, 81], width=SIZE, height=SIZE, log=lines.append)
    return root, written, lines


def test_stand_in_set_reads_back(nd_set):
    root, written, lines = nd_set
    assert written == [80, 81]
    data = DemoDataset(root, TASK, "ND", split=[80, 81], cameras=CAMS)
    assert len(data) == 2 and data.ids == [80, 81]
    firsts = []
    for demo in data:
        assert demo.stand_in and demo.meta["stand_in"] is True
        assert demo.fps == 30 and demo.cameras == list(CAMS) and demo.size == (SIZE, SIZE)
        n = demo.num_frames
        assert 60 < n < 280  # the oracle lifts the cube in a few seconds, then holds
        for cam in CAMS:
            t = demo.timestamps(cam)
            assert len(t) == n and np.allclose(t, np.arange(n) / 30)
        frames = demo.frames("front", uniform_indices(n, 8))
        assert frames.shape == (8, SIZE, SIZE, 3) and frames.dtype == np.uint8
        assert frames.std() > 5  # a rendered scene, not a blank image
        assert len(demo.frames("left", [n - 1])) == 1  # the last frame decodes in every camera
        depth = demo.depth("front", [0, n - 1])
        assert depth.shape == (2, SIZE, SIZE)
        assert 0.3 < np.median(depth) < 1.5  # metres from the front camera to the table
        firsts.append(demo.frames("front", [0])[0].astype(int))
        kf = demo.keyframes_doc
        assert kf["source"] == "ground_truth" and demo.keyframes == sorted(set(demo.keyframes))
        events = {e["event"]: e["frame"] for e in kf["events"]}
        assert {"gripper_close", "grasp:cube", "success", "subgoal:1"} <= set(events)
        assert events["gripper_close"] <= events["grasp:cube"] <= events["success"]
        assert events["success"] == n - 1 - HOLD_FRAMES  # stopped at success, then held
        picked = keyframe_indices(n, 16, demo.keyframes)
        assert len(picked) == 16 and set(demo.keyframes) <= set(picked.tolist())
    assert np.abs(firsts[0] - firsts[1]).mean() > 0.5  # different seeds, different scenes
    # Demo 80's first seed was failed on purpose: the retry seed is recorded and said.
    assert data[80].meta["seed"] == DEMO_SEED_START + 80 + 1000
    assert data[81].meta["seed"] == DEMO_SEED_START + 81
    assert "seed 3001080 (try 2" in data[80].meta["source"]
    assert data[81].meta["source"].startswith("roboreel.demos.synth ")
    assert any("seed 3000080 failed" in line for line in lines)
    assert sum("frames, seed" in line for line in lines) == 2
    assert not list((root / TASK / "ND").glob(".tmp-*"))  # the failed try left nothing
    cal = load_calibration(root)
    assert set(cal) == set(CAMS) and all(c["width"] == SIZE for c in cal.values())


def test_second_call_skips_complete_demos(nd_set):
    root, _, _ = nd_set
    lines: list[str] = []

    def no_simulator(*_args):
        raise AssertionError("a complete set must not start the simulator")

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(synth_mod, "make_synth_env", no_simulator)
        assert synthesize(root, TASK, "ND", [80, 81], width=SIZE, height=SIZE, log=lines.append) == []
    assert "2 of 2 complete, skipped" in lines[0]
    with pytest.raises(ValueError, match="one frame size per dataset root"):
        synthesize(root, TASK, "ND", [82], width=2 * SIZE, height=2 * SIZE)


def test_a_demo_is_the_same_rendered_alone_or_after_others_in_any_process(nd_set, tmp_path):
    """Demos 81 and 82 dealt to two processes (`jobs=2`): 81, first in its process, writes the
    files it has in the set, where it followed demo 80's two tries in the same env. A demo
    depends on its id alone, so a split over processes gives the data one process gives."""
    root, _, _ = nd_set
    assert synthesize(tmp_path, TASK, "ND", [81, 82], width=SIZE, height=SIZE, jobs=2, log=None) == [81, 82]
    one, other = root / TASK / "ND" / "081", tmp_path / TASK / "ND" / "081"
    files = sorted(f.name for f in one.iterdir() if f.name != "meta.json")  # meta has the time written
    assert files == sorted(f.name for f in other.iterdir() if f.name != "meta.json") and "keyframes.json" in files
    for name in files:
        assert (one / name).read_bytes() == (other / name).read_bytes(), name
    assert DemoDataset(tmp_path, TASK, "ND", split=[81, 82]).ids == [81, 82]


def test_stand_in_from_another_scene_version_is_redone(nd_set, tmp_path):
    """A stand-in rendered before a scene change (ENV_VERSION, DISTRACTOR_VERSION) or a revised
    oracle (the solver's revision) is stale; one from before revisions were recorded is revision 1."""
    import json
    import shutil

    root, _, _ = nd_set
    copy = tmp_path / "human"
    shutil.copytree(root, copy)
    args = (TASK, "ND", [80, 81], CAMS, True, False)
    assert synth_mod.pending_ids(copy, *args) == []
    meta_path = copy / TASK / "ND" / "081" / "meta.json"
    meta = json.loads(meta_path.read_text())
    assert meta["env_version"] == synth_mod.scene_versions(TASK, "ND")["env_version"]
    meta_path.write_text(json.dumps(meta | {"env_version": meta["env_version"] - 1}))
    assert synth_mod.pending_ids(copy, *args) == [81]
    meta_path.write_text(json.dumps({k: v for k, v in meta.items() if k != "oracle_revision"}))
    assert synth_mod.pending_ids(copy, *args) == []  # TASK's solver is at revision 1
    meta_path.write_text(json.dumps(meta | {"oracle_revision": meta["oracle_revision"] + 1}))
    assert synth_mod.pending_ids(copy, *args) == [81]


def test_pd_keypoints_land_on_rendered_objects(tmp_path):
    """The 2-D tracks of keypoints.npz hit the right objects in the segmentation rendered in
    the same frame, and cameras.json matches SAPIEN's own camera matrices."""
    seg: dict[str, dict[int, np.ndarray]] = {c: {} for c in CAMS}
    params, ids = {}, {}

    def observe(demo_id, i, obs, env):
        for cam in CAMS:
            seg[cam][i] = obs["sensor_data"][f"{cam}_camera"]["segmentation"][0, ..., 0].numpy()
        if i == 0:
            params.update({c: obs["sensor_param"][f"{c}_camera"] for c in CAMS})
            ids["cube"] = int(env.task_objects["cube"].entity.per_scene_id[0])
            ids["robot"] = {int(link.per_scene_id[0]) for link in env.agent.robot.links}
            links = env.agent.robot.links_map
            ids["fingers"] = {int(links[n].per_scene_id[0]) for n in FINGERS}
            ids["gripper"] = ids["fingers"] | {int(links["panda_hand"].per_scene_id[0])}

    assert synthesize(tmp_path, TASK, "PD", [80], width=SIZE, height=SIZE, observe=observe) == [80]
    demo = DemoDataset(tmp_path, TASK, "PD", split=[80], cameras=CAMS)[80]
    kp = demo.keypoints
    T = demo.num_frames
    assert kp.names[:3] == ["tcp", "left_fingertip", "right_fingertip"]
    assert {"cube_centre", "cube_top"} <= set(kp.names)
    assert kp.points_3d.shape == (T, len(kp.names), 3) and kp.kinds[0] == "hand"
    cube_z = kp.points_3d[:, kp.names.index("cube_centre"), 2]
    assert cube_z[-1] - cube_z[0] > 0.03  # the track follows the lifted cube
    cal = load_calibration(tmp_path)
    for cam in CAMS:
        check_calibration(cal[cam], params[cam], kp, cam)
    hits = {cam: on_segment(kp, seg[cam], cam, "cube_centre", {ids["cube"]}) for cam in CAMS}
    assert hits["front"] > 0.9, hits  # misses: frames where the fingers hide the centre
    assert np.mean(list(hits.values())) > 0.9, hits
    for tip in ("left_fingertip", "right_fingertip"):
        near = [on_segment(kp, seg[c], c, tip, ids["fingers"], window=1) for c in CAMS]
        assert np.mean(near) > 0.8 and max(near) > 0.95, (tip, near)  # (occlusion not modelled)
    # The TCP lies between the fingers (often over the gap): it must fall on the gripper,
    # i.e. inside the box spanned by the pixels of the hand and finger links.
    inside = [in_segment_box(kp, seg[c], c, "tcp", ids["gripper"]) for c in CAMS]
    assert np.mean(inside) > 0.9, inside


def check_calibration(c, sensor_param, kp, cam):
    """cameras.json agrees with SAPIEN's camera, and the stored 2-D tracks with cameras.json."""
    assert np.allclose(c["K"], sensor_param["intrinsic_cv"][0].numpy(), atol=1e-4)
    world_to_cam = np.linalg.inv(c["cam_to_world"])[:3]
    assert np.allclose(world_to_cam, sensor_param["extrinsic_cv"][0].numpy(), atol=1e-5)
    p = kp.points_3d.reshape(-1, 3).astype(np.float64)
    q = (p @ world_to_cam[:, :3].T + world_to_cam[:, 3]) @ c["K"].T
    uv = (q[:, :2] / q[:, 2:]).reshape(*kp.points_3d.shape[:2], 2)
    assert np.allclose(uv, kp.points_2d[cam], atol=1e-3)
    assert kp.visible[cam].any()


def pixels(kp, cam, name):
    k = kp.names.index(name)
    return np.floor(kp.points_2d[cam][:, k]).astype(int), kp.visible[cam][:, k]


def on_segment(kp, seg, cam, name, wanted, window=0) -> float:
    """Fraction of frames where `name` is visible whose pixel (+- window) shows `wanted` ids."""
    xy, vis = pixels(kp, cam, name)
    hits = []
    for i in np.flatnonzero(vis):
        x, y = xy[i]
        patch = seg[i][max(0, y - window) : y + window + 1, max(0, x - window) : x + window + 1]
        hits.append(bool(np.isin(patch, list(wanted)).any()))
    return float(np.mean(hits))


def in_segment_box(kp, seg, cam, name, wanted) -> float:
    """Fraction of frames where `name` projects inside the bounding box of `wanted` pixels."""
    xy, vis = pixels(kp, cam, name)
    hits = []
    for i in np.flatnonzero(vis):
        ys, xs = np.nonzero(np.isin(seg[i], list(wanted)))
        if not len(xs):
            continue  # the gripper is hidden in this view
        x, y = xy[i]
        hits.append(bool(xs.min() <= x <= xs.max() and ys.min() <= y <= ys.max()))
    return float(np.mean(hits))


def test_source_names_the_generator(nd_set):
    root, _, _ = nd_set
    meta = json.loads((root / TASK / "ND" / "081" / "meta.json").read_text())
    assert "oracle rollout rendered from the calibrated cameras, seed 3000081" in meta["source"]


PARENT = """
import os, sys, time
from concurrent.futures import ProcessPoolExecutor
import multiprocessing
from roboreel.demos.synth import die_with_parent
with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"),
                         initializer=die_with_parent, initargs=(os.getpid(),)) as pool:
    print(pool.submit(os.getpid).result(), flush=True)
    pool.submit(time.sleep, 60)
    time.sleep(60)
"""


def test_a_renderer_ends_with_the_synth_that_started_it():
    """`synth jobs=N`'s renderers get the parent death signal: a killed synth leaves none rendering."""
    import os
    import signal
    import subprocess
    import sys
    import time

    parent = subprocess.Popen([sys.executable, "-c", PARENT], stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    for _ in range(100):  # the kernel signals it at once; it may take a moment to exit
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        os.kill(child, signal.SIGKILL)
        raise AssertionError("the renderer outlived the synth that started it")
