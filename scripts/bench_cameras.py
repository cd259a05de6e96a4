"""Benchmark: a camera policy's evaluation with its cameras rendered at every step or when read.

Printed side by side in one run (asserts nothing), and appended to results/bench/cameras.txt
with --out. pick_cube, the reference `RandomPolicy(chunk, cameras=[front, hand])` (a camera
policy that reads its images once a chunk), the same bank entries and actions in each mode:

1. the cost of one env step at each camera size: ManiSkill's full step (physics, success,
   both cameras rendered and read), the step with the sensors left out (physics and the
   success evaluation), and one capture of both cameras alone;
2. env steps per second through the runner's loop (`RolloutWorker.run`, restores included)
   with `eval.camera_render=every_step` (eager) and `on_demand` (lazy), and the ideal this
   script measures itself on the same env: a bare loop of N steps with the sensors left out
   and one capture per N-step chunk. Chunks 1, 4, 10, 50; 64x64 and 224x224. The modes run in
   alternating blocks (the median of `--repeats`), so a drift of the machine hits all three.

    python scripts/bench_cameras.py [--rollouts 3] [--steps 100] [--repeats 3] [--out results/bench/cameras.txt]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")
REPO = Path(__file__).resolve().parents[1]
CAMERAS = ("front", "hand")
CHUNKS = (1, 4, 10, 50)
SIZES = (64, 224)
# The targets: lazy within 15 % of the ideal at every chunk; lazy over eager at two points.
IDEAL_SHARE = 0.85
SPEEDUP_TARGETS = {(64, 4): 2.5, (224, 50): 6.0}


def compose(*overrides):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from roboreel.config import register_configs

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        return hydra_compose("config", overrides=list(overrides))


def camera_cfg(size: int, chunk: int, mode: str, steps: int):
    return compose("suite=PD", "suite.setting=clean", "eval.progress_bar=false", "policy=random",
                   f"policy.model.chunk={chunk}", f"+policy.model.cameras=[{','.join(CAMERAS)}]",
                   f"env.camera_width={size}", f"env.camera_height={size}", f"task.max_episode_steps={steps}",
                   f"eval.camera_render={mode}")


def make_worker(cfg):
    from roboreel.protocol.worker import RolloutWorker

    return RolloutWorker(cfg, dict(task="pick_cube", suite="PD-clean", policy="random", config_hash="bench"))


def runner_steps_per_s(worker, rollouts: int) -> tuple[float, list]:
    """Env steps per second of `rollouts` rollouts through the runner's loop, and their action digests."""
    from roboreel.protocol.cell import run_plan

    t0 = time.perf_counter()
    records = list(worker.run(run_plan(0, rollouts, 3, with_demos=False)))
    return sum(r.steps for r in records) / (time.perf_counter() - t0), [r.action_sha256 for r in records]


def ideal_steps_per_s(env, bank, rollouts: int, chunk: int) -> float:
    """The same rollouts as a bare loop: sensors left out of each step, one capture per chunk."""
    from roboreel.banks import restore

    u, space, n = env.unwrapped, env.action_space, 0
    t0 = time.perf_counter()
    for i in range(rollouts):
        entry = bank.entry(i)
        restore(env, entry)
        rng, done = np.random.default_rng(entry.seed), False
        while not done:
            u.capture_sensors()
            for action in rng.uniform(space.low, space.high, size=(chunk, 8)).astype(np.float32):
                _, _, terminated, truncated, _ = env.step(action)
                n += 1
                if terminated or truncated:
                    done = True
                    break
    return n / (time.perf_counter() - t0)


def step_breakdown(size: int, steps: int = 60) -> dict:
    """ms per call at one camera size: the full step, the step without sensors, one capture of both cameras."""
    from roboreel.banks import EvaluationBank, restore
    from roboreel.tasks import make_env

    bank, out = EvaluationBank(task="pick_cube", distract=False), {}
    for name, lazy in (("step", False), ("physics", True)):
        env = make_env("pick_cube", cameras=CAMERAS, camera_width=size, camera_height=size, sensors_on_demand=lazy)
        restore(env, bank.entry(0))
        hold = np.hstack([env.unwrapped.agent.robot.get_qpos()[0, :7].numpy(), 1.0]).astype(np.float32)
        t0 = time.perf_counter()
        for _ in range(steps):
            env.step(hold)
        out[name] = 1e3 * (time.perf_counter() - t0) / steps
        if lazy:
            t0 = time.perf_counter()
            for _ in range(steps):
                env.unwrapped.capture_sensors()
            out["capture"] = 1e3 * (time.perf_counter() - t0) / steps
        env.close()
    return out


def measure(size: int, chunk: int, args) -> dict:
    """Median steps/s of eager, lazy and ideal, in alternating blocks; and whether eager and lazy executed the same."""
    workers = {mode: make_worker(camera_cfg(size, chunk, mode, args.steps)) for mode in ("every_step", "on_demand")}
    lazy_env = workers["on_demand"].envs.envs[0]
    got: dict[str, list] = {"eager": [], "lazy": [], "ideal": []}
    digests = {}
    try:
        for _ in range(args.repeats):
            rate, digests["every_step"] = runner_steps_per_s(workers["every_step"], args.rollouts)
            got["eager"].append(rate)
            rate, digests["on_demand"] = runner_steps_per_s(workers["on_demand"], args.rollouts)
            got["lazy"].append(rate)
            got["ideal"].append(ideal_steps_per_s(lazy_env, workers["on_demand"].bank, args.rollouts, chunk))
    finally:
        for w in workers.values():
            w.close()
    out = {k: float(np.median(v)) for k, v in got.items()}
    out["same_actions"] = digests["every_step"] == digests["on_demand"]
    return out


def table(rows: dict) -> list[str]:
    head = f"{'size':>7s} {'chunk':>5s} {'eager/s':>9s} {'lazy/s':>9s} {'ideal/s':>9s} {'lazy/eager':>10s} {'lazy/ideal':>10s}  same actions"
    lines = [head]
    for (size, chunk), r in rows.items():
        speedup, share = r["lazy"] / r["eager"], r["lazy"] / r["ideal"]
        marks = []
        if share < IDEAL_SHARE:
            marks.append(f"lazy/ideal under {IDEAL_SHARE}")
        target = SPEEDUP_TARGETS.get((size, chunk))
        if target:
            marks.append(f"target lazy/eager >= {target}: {'met' if speedup >= target else 'MISSED'}")
        lines.append(f"{size:>3d}x{size:<3d} {chunk:5d} {r['eager']:9.1f} {r['lazy']:9.1f} {r['ideal']:9.1f} "
                     f"{speedup:10.2f} {share:10.3f}  {str(r['same_actions']):5s} {'; '.join(marks)}")
    shares = [r["lazy"] / r["ideal"] for r in rows.values()]
    lines.append(f"lazy/ideal: {min(shares):.3f} at worst (target >= {IDEAL_SHARE} at every chunk: "
                 f"{'met' if min(shares) >= IDEAL_SHARE else 'MISSED'})")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rollouts", type=int, default=3)
    ap.add_argument("--steps", type=int, default=100, help="each rollout's horizon (random never succeeds)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sizes", default=",".join(map(str, SIZES)))
    ap.add_argument("--chunks", default=",".join(map(str, CHUNKS)))
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    sizes, chunks = [int(s) for s in args.sizes.split(",")], [int(c) for c in args.chunks.split(",")]
    out = [f"# python scripts/bench_cameras.py --rollouts {args.rollouts} --steps {args.steps} --repeats {args.repeats}, "
           f"{time.strftime('%Y-%m-%d %H:%M')}, {os.cpu_count()} cores",
           f"1. one env step, pick_cube, cameras {'+'.join(CAMERAS)} (ms per call, {60} calls)",
           f"{'size':>7s} {'full step':>10s} {'physics+success':>16s} {'capture':>9s}"]
    for size in sizes:
        b = step_breakdown(size)
        out.append(f"{size:>3d}x{size:<3d} {b['step']:10.2f} {b['physics']:16.2f} {b['capture']:9.2f}")
    print("\n".join(out), flush=True)
    out += ["", f"2. env steps/s through the runner (random policy reading {'+'.join(CAMERAS)}, {args.rollouts} rollouts x "
            f"{args.steps} steps, restores included; median of {args.repeats} alternating blocks)"]
    rows = {(s, c): measure(s, c, args) for s in sizes for c in chunks}
    out += table(rows)
    print("\n".join(out[-len(rows) - 3:]), flush=True)
    if args.out:
        with open(args.out, "a") as f:
            f.write("\n".join(out) + "\n\n")


if __name__ == "__main__":
    main()
