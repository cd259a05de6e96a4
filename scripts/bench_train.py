"""Training cost of each learned preset: steps/s and peak memory here, parameter counts.

    python scripts/bench_train.py [--presets vid2robot_tiny,vid2robot_cpu,uniskill_tiny,vid_pi05_uniform_tiny]
        [--steps 20] [--threads 1] [--full vid2robot,uniskill,vid_pi05_uniform]
        # --full: parameter counts (pi0.5 on the meta device, nothing allocated) and, with CUDA,
        # forward + backward at the paper's batch (pi0.5: batch 2, as issue 13 asks)

Batches come from each learner's own `batch` over a synthetic training set of random
frames in its shapes (the real data's loading cost is in the training runs' metrics.jsonl),
so this prints what the network, its losses and its optimiser step cost. Peak memory is the process's max RSS (CPU) or torch's peak (CUDA).
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


FULL_BATCH = {"vid_pi05_uniform": 2, "vid_pi05_keyframes": 2, "vlm_pi05": 2, "expert_pi05": 2}


def compose(policy: str, overrides: tuple[str, ...] = ()):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from roboreel.config import register_configs

    register_configs()
    with initialize_config_dir(str(ROOT / "conf"), version_base="1.3"):
        return hydra_compose("train", overrides=[f"policy={policy}", "logger=none", *overrides])


def synthetic_set(learner, episodes: int = 4, steps: int = 120, prompts: int = 4):
    """A `TrainingSet` of random frames in the learner's shapes, so any learner's own
    `batch` can draw from it (depth too when the learner reads it)."""
    from roboreel.training.data import RobotEpisode, TaskData, TrainingSet

    rng = np.random.default_rng(0)
    h, w = learner.image_size
    depth_cams = tuple(getattr(learner, "depth_cameras", ()))

    def frames(n):
        return rng.integers(0, 255, (n, h, w, 3), dtype=np.uint8)

    eps = [RobotEpisode(f"ep{i}", i, rng.uniform(-1, 1, (steps, 8)).astype(np.float32),
                        rng.normal(size=(steps + 1, 36)).astype(np.float32),
                        {c: frames(steps + 1) for c in learner.cameras},
                        {c: rng.uniform(0.2, 2, (steps + 1, h, w)).astype(np.float32) for c in depth_cams})
           for i in range(episodes)]
    videos = {i: frames(steps * 2) for i in range(prompts)}
    depth = {i: rng.uniform(0.2, 2, (steps * 2, h, w)).astype(np.float32) for i in videos} if depth_cams else {}
    # What a learner reads of a training video besides its frames (pi0.5: length, keyframes).
    demos = {i: SimpleNamespace(demo_id=i, num_frames=steps * 2, keyframes=[0, steps, steps * 2 - 1])
             for i in videos}
    return TrainingSet([TaskData("pick_cube", eps, videos, {}, [], depth, demos)])


def build(policy: str, device: str, overrides: tuple[str, ...] = ()):
    from roboreel.config import build as build_node

    cfg = compose(policy, overrides)
    learner = build_node(cfg.policy.learner)
    data = synthetic_set(learner)
    model = learner.build_model(data.stats, ["pick_cube"]).to(device)
    return cfg, learner, model, data


def bench(policy: str, steps: int, device: str = "cpu", batch: int | None = None,
          overrides: tuple[str, ...] = ()) -> dict:
    cfg, learner, model, data = build(policy, device, overrides)
    opt, sched = learner.optimizer(model, 10_000)
    bs = batch or int(cfg.train.batch_size)
    batch_data = learner.batch(data, np.random.default_rng(0), bs)
    if device == "cuda":
        torch.cuda.reset_peak_memory_stats()
    times = []
    for i in range(steps + 2):  # two warm-up steps
        t0 = time.perf_counter()
        loss, _ = learner.loss(model, batch_data)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        if device == "cuda":
            torch.cuda.synchronize()
        if i >= 2:
            times.append(time.perf_counter() - t0)
    peak = (torch.cuda.max_memory_allocated() / 2**30 if device == "cuda"
            else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20)
    return dict(policy=policy, batch=bs, steps_per_s=1 / np.mean(times), peak_gib=peak,
                params_m=sum(p.numel() for p in model.parameters()) / 1e6, planned_steps=int(cfg.train.steps))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--presets", default="vid2robot_tiny,vid2robot_cpu,uniskill_tiny,vid_pi05_uniform_tiny")
    ap.add_argument("--full", default="vid2robot,uniskill,vid_pi05_uniform")
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--variant", action="append", default=[], metavar="'LABEL: PRESET OVERRIDE...'",
                    help="a preset with Hydra overrides, timed beside the presets "
                         "(e.g. 'stem: vid2robot_cpu policy.net.stem=[[24,4,4],[48,3,2],[96,3,2]]')")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    print(f"torch threads: {args.threads}; device cpu")
    print(f"{'preset':<24}{'batch':>6}{'steps/s':>10}{'planned':>9}{'minutes':>9}{'peak GiB':>10}{'params M':>10}")
    runs = [(p, p, ()) for p in filter(None, args.presets.split(","))]
    for v in args.variant:
        label, _, spec = v.partition(":")
        preset, *overrides = spec.split()
        runs.append((label.strip(), preset, tuple(overrides)))
    for p, preset, overrides in runs:
        r = bench(preset, args.steps, overrides=overrides)
        minutes = r["planned_steps"] / r["steps_per_s"] / 60
        print(f"{p:<24}{r['batch']:>6}{r['steps_per_s']:>10.2f}{r['planned_steps']:>9}{minutes:>9.1f}"
              f"{r['peak_gib']:>10.2f}{r['params_m']:>10.2f}")
    for p in filter(None, args.full.split(",")):
        on = "meta" if p in FULL_BATCH else "cpu"  # pi0.5's 3.4 B are counted without allocating
        with torch.device(on):
            _, _, model, _ = build(p, on)
        vocab = f" (vocabulary {len(model.tokenizer)}: PaliGemma's has 257,152)" if hasattr(model, "tokenizer") else ""
        print(f"{p:<24} full config: {sum(q.numel() for q in model.parameters()) / 1e6:.1f} M parameters{vocab}")
        del model
        if torch.cuda.is_available():
            r = bench(p, 3, "cuda", batch=FULL_BATCH.get(p))
            print(f"{p:<24} CUDA batch {r['batch']}: {r['steps_per_s']:.2f} steps/s, peak {r['peak_gib']:.1f} GiB (80 GB budget)")
        else:
            print(f"{p:<24} no CUDA here: forward+backward at the paper's batch not measured")


if __name__ == "__main__":
    main()
