"""Benchmark: what evaluating a tiny learned policy costs beside the random policy, same cell.

Runs one cell (a task of a suite, the same bank entries, a fixed horizon with no early
stop, the serial executor) through `roboreel.run` for each policy and prints wall time
and the ratio to random, side by side (asserts nothing). Random is timed twice: blind
(nothing rendered) and rendering the learned policies' cameras unread, so the table
separates the simulator's rendering from the policy's own compute. The target (issue 12):
a tiny learned policy <= 1.3x random.

    python scripts/bench_eval.py --data-root ~/.cache/roboreel/smoke \
        --checkpoints ~/.cache/roboreel/smoke/checkpoints [--task pick_cube] [--rollouts 4] [--steps 150] [--size 64]

The checkpoints are the tiny presets' (e.g. from scripts/smoke_table.sh, whose data are
recorded at 64x64: the evaluation renders at that size). Run it once before timing on a new
data root: the first cell that shows demos synthesises the stand-ins it has not yet shown
(~2 s each), which is data generation, not evaluation (measured: 2.51x instead of 1.24x).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")
REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def compose(*overrides):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from roboreel.config import register_configs

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        return hydra_compose("config", overrides=list(overrides))


def timed(args, policy: str, *extra: str) -> float:
    import roboreel

    with tempfile.TemporaryDirectory() as out:
        cfg = compose("suite=ND", f"task={args.task}", f"policy={policy}", f"eval.rollouts={args.rollouts}",
                      f"task.max_episode_steps={args.steps}", "eval.stop_on_success=false",
                      "eval.progress_bar=false", f"data.root={args.data_root}",
                      f"checkpoints_dir={args.checkpoints}", "demos.synth.cameras=[front]", f"results_dir={out}",
                      f"env.camera_width={args.size}", f"env.camera_height={args.size}",
                      f"demos.synth.width={args.size}", f"demos.synth.height={args.size}", *extra)
        start = time.perf_counter()
        roboreel.run(cfg)
        return time.perf_counter() - start


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data-root", required=True)
    ap.add_argument("--checkpoints", required=True)
    ap.add_argument("--task", default="pick_cube")
    ap.add_argument("--rollouts", type=int, default=4)
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--size", type=int, default=64, help="camera size the checkpoints' data were recorded at")
    ap.add_argument("--policies", default="vid2robot_tiny,uniskill_tiny")
    args = ap.parse_args(argv)
    rows = [("random (blind)", timed(args, "random")),
            ("random (front+hand rendered)", timed(args, "random", "+policy.model.cameras=[front,hand]"))]
    for p in filter(None, args.policies.split(",")):
        rows.append((p, timed(args, p)))
    base = rows[1][1]
    print(f"{args.task} ND, {args.rollouts} rollouts x {args.steps} steps, {args.size}x{args.size} cameras, serial executor")
    print(f"{'policy':<32}{'wall s':>9}{'x blind':>9}{'x random+cams':>15}")
    for name, secs in rows:
        print(f"{name:<32}{secs:>9.1f}{secs / rows[0][1]:>9.2f}{secs / base:>15.2f}")


if __name__ == "__main__":
    main()
