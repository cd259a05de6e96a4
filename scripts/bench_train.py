"""Training cost of each learned preset: steps/s and peak memory here, parameter counts.

    python scripts/bench_train.py [--presets vid2robot_tiny,vid2robot_cpu] [--steps 20] [--threads 1]
        [--full vid2robot]   # parameter count (and, with CUDA, forward+backward at the paper's batch)

Batches are random tensors of the preset's shapes (the loop's data cost is measured by
the training runs themselves, in their metrics.jsonl), so this prints what the network
and its losses cost. Peak memory is the process's max RSS (CPU) or torch's peak (CUDA).
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def compose(policy: str):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from roboreel.config import register_configs

    register_configs()
    with initialize_config_dir(str(ROOT / "conf"), version_base="1.3"):
        return hydra_compose("train", overrides=[f"policy={policy}", "logger=none"])


def fake_batch(net: dict, cameras, batch: int, rng: np.random.Generator, tasks: int = 1) -> dict:
    s, p, c = net["image_size"], net["prompt_frames"], net["chunk"]

    def frames(n):
        return rng.integers(0, 255, (batch, n, s, s, 3), dtype=np.uint8)

    clips = min(batch, net.get("prompts_per_task") or batch)
    return dict(prompt=frames(p)[:clips], prompt_index=rng.integers(0, clips, batch), robot_video=frames(p), state={cam: frames(net["state_frames"]) for cam in cameras},
                proprio=rng.normal(size=(batch, 36)).astype(np.float32),
                actions=rng.uniform(-1, 1, (batch, c, 8)).astype(np.float32),
                task_index=rng.integers(0, tasks, batch))


def fake_stats() -> dict:
    return dict(action_min=-np.ones(8, np.float32), action_max=np.ones(8, np.float32),
                delta_min=-np.ones(8, np.float32) / 10, delta_max=np.ones(8, np.float32) / 10,
                proprio_mean=np.zeros(36, np.float32), proprio_std=np.ones(36, np.float32))


def build(policy: str, device: str):
    from roboreel.protocol.worker import build as build_node

    cfg = compose(policy)
    learner = build_node(cfg.policy.learner)
    model = learner.build_model(fake_stats(), ["pick_cube"]).to(device)
    return cfg, learner, model


def bench(policy: str, steps: int, device: str = "cpu", batch: int | None = None) -> dict:
    cfg, learner, model = build(policy, device)
    opt, sched = learner.optimizer(model, 10_000)
    bs = batch or int(cfg.train.batch_size)
    rng = np.random.default_rng(0)
    data = fake_batch(dict(learner.net, prompts_per_task=learner.prompts_per_task), learner.cameras, bs, rng)
    if device == "cuda":
        torch.cuda.reset_peak_memory_stats()
    times = []
    for i in range(steps + 2):  # two warm-up steps
        t0 = time.perf_counter()
        loss, _ = learner.loss(model, data)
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
    ap.add_argument("--presets", default="vid2robot_tiny,vid2robot_cpu")
    ap.add_argument("--full", default="vid2robot")
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    print(f"torch threads: {args.threads}; device cpu")
    print(f"{'preset':<24}{'batch':>6}{'steps/s':>10}{'planned':>9}{'minutes':>9}{'peak GiB':>10}{'params M':>10}")
    for p in filter(None, args.presets.split(",")):
        r = bench(p, args.steps)
        minutes = r["planned_steps"] / r["steps_per_s"] / 60
        print(f"{p:<24}{r['batch']:>6}{r['steps_per_s']:>10.2f}{r['planned_steps']:>9}{minutes:>9.1f}"
              f"{r['peak_gib']:>10.2f}{r['params_m']:>10.2f}")
    for p in filter(None, args.full.split(",")):
        _, _, model = build(p, "cpu")
        print(f"{p:<24} full config: {sum(q.numel() for q in model.parameters()) / 1e6:.1f} M parameters")
        if torch.cuda.is_available():
            r = bench(p, 3, "cuda")
            print(f"{p:<24} CUDA batch {r['batch']}: {r['steps_per_s']:.2f} steps/s, peak {r['peak_gib']:.1f} GiB (80 GB budget)")
        else:
            print(f"{p:<24} no CUDA here: forward+backward at the paper's batch not measured")


if __name__ == "__main__":
    main()
