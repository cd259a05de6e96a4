"""Writing demos with DemoWriter and reading them back with DemoDataset."""

from __future__ import annotations

import json

import numpy as np
import pytest

from roboreel.demos import (
    Demo,
    DemoDataError,
    DemoDataset,
    DemoWriter,
    check_dataset,
    demo_dir,
    format_ids,
    load_calibration,
    parse_ids,
    split_ids,
    write_calibration,
)
from roboreel.demos.__main__ import main

H, W, T = 48, 64, 40
TASK = "pick_cube"


def grey(t: int) -> int:
    """Frame t of the front camera is uniform grey 10 + 6t: survives compression, decodes to t."""
    return 10 + 6 * t


def frame_pattern(t: int) -> np.ndarray:
    img = np.full((H, W, 3), grey(t), np.uint8)
    img[:8, :8] = 255 - grey(t)  # a corner marker so the encoder sees structure
    return img


def decoded_t(frames: np.ndarray) -> list[int]:
    """Recover frame numbers from the centre of decoded front frames."""
    centre = frames[:, 16:40, 16:56].astype(float).mean(axis=(1, 2, 3))
    return np.rint((centre - 10) / 6).astype(int).tolist()


def write_demo(root, demo_id, condition="ND", codec="auto", num_frames=T, **extra):
    with DemoWriter(
        root,
        TASK,
        condition,
        demo_id,
        fps=30,
        cameras=("front", "left"),
        source="test",
        codec=codec,
    ) as w:
        for t in range(num_frames):
            img = frame_pattern(t)
            depth = np.full((H, W), 0.5 + 0.001 * t)
            depth[0, 0] = np.nan  # no reading
            w.add_frame(
                {"front": img, "left": 255 - img},
                depth={"front": depth},
                t={"front": 100 + t / 30, "left": 100 + t / 30 + 0.002},
            )
        if "keyframes" in extra:
            w.set_keyframes(extra["keyframes"], events=[{"frame": 20, "event": "grasp"}])
        if "keypoints" in extra:
            w.set_keypoints(**extra["keypoints"])
    return demo_dir(root, TASK, condition, demo_id)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    root = tmp_path_factory.mktemp("demos")
    names = ["thumb", "cube_corner"]
    p3 = np.random.default_rng(0).normal(size=(T, 2, 3)).astype(np.float32)
    kp = {
        "points_3d": p3,
        "names": names,
        "kinds": ["hand", "object"],
        "points_2d": {"front": np.ones((T, 2, 2))},
        "visible": {"front": np.ones((T, 2), bool)},
    }
    write_demo(root, 80, keyframes=[39, 0, 20, 20], keypoints=kp)
    write_demo(root, 81)
    write_demo(root, 82, codec="mpeg4")  # the fallback encoder must round-trip too
    return root


def test_meta_shapes_and_timestamps(root):
    demo = DemoDataset(root, TASK, "ND", split=[80, 81, 82], cameras=("front", "left"))[80]
    assert (demo.num_frames, demo.fps, demo.size, demo.stand_in) == (T, 30.0, (H, W), True)
    assert demo.cameras == ["front", "left"] and demo.meta["depth_cameras"] == ["front"]
    assert demo.meta["source"] == "test" and demo.meta["task"] == TASK
    ts = demo.timestamps("left")
    assert ts.shape == (T,) and ts[0] == pytest.approx(100.002) and ts[30] == pytest.approx(101.002)


def test_frames_are_the_requested_ones(root):
    for demo_id in (80, 82):  # libx264 and mpeg4
        demo = Demo(demo_dir(root, TASK, "ND", demo_id))
        frames = demo.frames("front", [0, 10, 39])
        assert frames.shape == (3, H, W, 3) and frames.dtype == np.uint8
        assert decoded_t(frames) == [0, 10, 39]
        # Any order and repeats; the output follows the request.
        assert decoded_t(demo.frames("front", np.array([39, 5, 5, 0]))) == [39, 5, 5, 0]
        left = demo.frames("left", [10]).astype(int)
        assert abs(left[0, 24, 32, 0] - (255 - grey(10))) <= 3


def test_frames_resize_and_bad_index(root):
    demo = Demo(demo_dir(root, TASK, "ND", 81))
    small = demo.frames("front", [7], size=(24, 32))
    assert small.shape == (1, 24, 32, 3) and decoded_t(small) == [7]
    assert demo.frames("front", []).shape == (0, H, W, 3)
    with pytest.raises(IndexError, match=r"\[40\] outside \[0, 39\]"):
        demo.frames("front", [0, 40])
    with pytest.raises(DemoDataError, match="camera 'right'"):
        demo.frames("right", [0])


def test_depth_keyframes_keypoints(root):
    demo = Demo(demo_dir(root, TASK, "ND", 80))
    d = demo.depth("front", [0, 39])
    assert d.dtype == np.float32 and d.shape == (2, H, W)
    assert d[0, 5, 5] == pytest.approx(0.5) and d[1, 5, 5] == pytest.approx(0.539)
    assert d[0, 0, 0] == 0.0  # NaN was stored as "no reading"
    assert demo.keyframes == [0, 20, 39]
    assert demo.keyframes_doc["source"] == "ground_truth"
    kp = demo.keypoints
    assert kp.names == ["thumb", "cube_corner"] and kp.kinds == ["hand", "object"]
    assert kp.points_3d.shape == (T, 2, 3) and set(kp.points_2d) == {"front"}
    assert kp.visible["front"].dtype == bool
    other = Demo(demo_dir(root, TASK, "ND", 81))
    assert other.keyframes is None and other.keypoints is None
    with pytest.raises(DemoDataError, match="left depth missing"):
        other.depth("left", [0])


def test_splits_and_id_lists():
    assert split_ids("train") == list(range(80)) and split_ids("eval") == list(range(80, 100))
    assert parse_ids("80-82,90, 5") == [5, 80, 81, 82, 90]
    assert format_ids([90, 80, 81, 82, 5]) == "5,80-82,90"
    with pytest.raises(ValueError, match="known: train, eval, all"):
        split_ids("test")


def test_missing_demos_are_listed(root):
    with pytest.raises(DemoDataError) as err:
        DemoDataset(root, TASK, "ND", split="eval")
    msg = str(err.value)
    assert isinstance(err.value, FileNotFoundError)
    assert "17 of 20 demos missing: ids 83-99" in msg
    assert "data.root=" in msg
    assert f"python -m roboreel.demos synth task={TASK} condition=ND ids=83-99 root=" in msg
    with pytest.raises(DemoDataError, match="right.mp4"):
        check_dataset(root, TASK, "ND", [80], cameras=("front", "right"))
    with pytest.raises(DemoDataError, match="demo 081: missing left_depth.npz"):
        check_dataset(root, TASK, "ND", [80, 81], cameras=("front", "left"), depth=True)
    with pytest.raises(ValueError, match="ED uses the WD videos"):
        DemoDataset(root, TASK, "ED")


def test_writer_is_atomic(tmp_path):
    with pytest.raises(RuntimeError, match="boom"):
        with DemoWriter(tmp_path, TASK, "WD", 3, cameras=("front",)) as w:
            w.add_frame({"front": frame_pattern(0)})
            raise RuntimeError("boom")
    assert list((tmp_path / TASK / "WD").iterdir()) == []  # neither demo nor temp folder
    # A writer killed before close leaves only a dot folder: the demo counts as missing.
    w = DemoWriter(tmp_path, TASK, "WD", 4, cameras=("front",))
    w.add_frame({"front": frame_pattern(0)})
    with pytest.raises(DemoDataError, match="ids 4"):
        check_dataset(tmp_path, TASK, "WD", [4])
    w.close()
    check_dataset(tmp_path, TASK, "WD", [4])
    with pytest.raises(FileExistsError):
        DemoWriter(tmp_path, TASK, "WD", 4, cameras=("front",))
    with pytest.raises(ValueError, match="even width and height"):
        with DemoWriter(tmp_path, TASK, "WD", 5, cameras=("front",)) as w:
            w.add_frame({"front": np.zeros((47, 64, 3), np.uint8)})
    assert sorted(p.name for p in (tmp_path / TASK / "WD").iterdir()) == ["004"]


def test_writer_validates_keyframes(tmp_path):
    with pytest.raises(ValueError, match=r"keyframes \[9\] outside \[0, 1\]"):
        with DemoWriter(tmp_path, TASK, "ND", 0, cameras=("front",)) as w:
            for t in range(2):
                w.add_frame({"front": frame_pattern(t)})
            w.set_keyframes([0, 9])
    assert not demo_dir(tmp_path, TASK, "ND", 0).exists()


def test_calibration_roundtrip(tmp_path):
    K = [[500, 0, 32], [0, 500, 24], [0, 0, 1]]
    write_calibration(
        tmp_path,
        {
            "front": {"width": W, "height": H, "K": K, "cam_to_world": np.eye(4)},
            "egocentric": {"width": W, "height": H, "K": K, "cam_to_world": None},
        },
    )
    cal = load_calibration(tmp_path)
    assert cal["front"]["K"].shape == (3, 3)
    assert np.allclose(cal["front"]["cam_to_world"], np.eye(4))
    assert cal["egocentric"]["cam_to_world"] is None
    assert json.loads((tmp_path / "cameras.json").read_text())["convention"] == "opencv"


def test_cli(root, capsys):
    assert main(["check", str(root), TASK, "ND", "--ids", "80-82", "--cameras", "front,left"]) == 0
    assert "OK: 3 demos" in capsys.readouterr().out
    assert main(["check", str(root), TASK, "ND"]) == 1
    assert "ids 83-99" in capsys.readouterr().err
    assert main(["synth", f"task={TASK}", "condition=XX"]) == 2  # bad arguments: no simulation


def test_layout_doc_names_every_file():
    from pathlib import Path

    from roboreel.demos import layout

    doc = (Path(layout.__file__).parent / "LAYOUT.md").read_text()
    names = [layout.META, layout.TIMESTAMPS, layout.KEYFRAMES, layout.VLM_CACHE]
    names += [layout.KEYPOINTS, layout.CALIBRATION, "<camera>.mp4", "<camera>_depth.npz"]
    for name in names:
        assert name in doc  # the layout's one home; the module's docstring points at it
    assert "roboreel/demos/LAYOUT.md" in layout.__doc__
