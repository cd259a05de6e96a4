"""Contact sheets: every task's front view at reset, with distractors, and at oracle success.

    python scripts/contact_sheet.py tasks   [--out docs/tasks.png]          # the ten scenes
    python scripts/contact_sheet.py robot   [--out docs/robot_visuals.png]  # full vs low-poly Panda

The `robot` sheet renders the same state with both robot visual variants (front, left
and wrist cameras) so the low-poly speed-up can be checked by eye.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")
SIZE = 256


def _label(img: np.ndarray, text: str) -> np.ndarray:
    import cv2

    img = np.ascontiguousarray(img)
    cv2.putText(img, text, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(img, text, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    return img


def _front(obs, cam="front") -> np.ndarray:
    return obs["sensor_data"][f"{cam}_camera"]["rgb"][0].numpy()


def _solved_view(env, task: str) -> np.ndarray:
    from roboreel.oracles import SOLVERS, PandaPlanner, run_solver

    res = run_solver(env, SOLVERS.get(task), PandaPlanner(env.unwrapped))
    obs = env.unwrapped.get_obs()
    return _label(_front(obs), "oracle: " + ("success" if res["success"] else "FAILED"))


def _distracted_reset(env, seed: int) -> dict:
    from roboreel.tasks.base import LayoutError

    for k in range(50):  # the first seed from `seed` on with a valid distracted layout
        try:
            return env.reset(seed=seed + k, options=dict(reconfigure=True))[0]
        except LayoutError:
            continue
    raise LayoutError(f"no distracted layout in seeds {seed}..{seed + 49}")


def task_row(task: str, seed: int = 0) -> np.ndarray:
    from roboreel.tasks import TASKS, make_env

    kw = dict(cameras=["front"], camera_width=SIZE, camera_height=SIZE)
    env = make_env(task, **kw)
    obs, _ = env.reset(seed=seed, options=dict(reconfigure=True))
    clean = _label(_front(obs), f"{task}: reset")
    solved = _solved_view(env, task)
    env.close()
    env = make_env(task, distract=True, **kw)
    obs = _distracted_reset(env, seed + TASKS.names().index(task))  # another seed per task: other clutter
    names = ",".join(env.unwrapped.distractor_names)
    distracted = _label(_front(obs), f"distract: {names}")
    env.close()
    return np.concatenate([clean, distracted, solved], axis=1)


def robot_sheet() -> np.ndarray:
    from roboreel.tasks import make_env

    rows = []
    for visuals in ("original", "lowpoly"):
        env = make_env("pick_cube", cameras=["left", "right", "hand"], camera_width=SIZE,
                       camera_height=SIZE, robot_visuals=visuals)
        obs, _ = env.reset(seed=3)
        rows.append(np.concatenate([_label(_front(obs, c), f"{visuals}: {c}") for c in ("left", "right", "hand")], 1))
        env.close()
    return np.concatenate(rows, axis=0)


def main() -> None:
    import imageio.v3 as iio

    from roboreel.tasks import TASKS

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sheet", choices=["tasks", "robot"])
    ap.add_argument("--out", type=Path)
    ap.add_argument("--tasks", nargs="*", default=None)
    args = ap.parse_args()
    if args.sheet == "robot":
        image, out = robot_sheet(), args.out or Path("docs/robot_visuals.png")
    else:
        image = np.concatenate([task_row(t) for t in (args.tasks or TASKS.names())], axis=0)
        out = args.out or Path("docs/tasks.png")
    out.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(out, image)
    print(f"wrote {out} ({image.shape[1]}x{image.shape[0]})")


if __name__ == "__main__":
    main()
