"""Benchmark: what the openpi client adds to a call, over the server's own time, on loopback.

A fake openpi server (openpi's protocol, `baselines.pi05.fake_server`) answers each observation
with a (50, 8) chunk and reports its own time (``server_timing.infer_ms``, as openpi's server
does). The client side is timed twice: the raw `infer` of openpi-client (msgpack-numpy over a
websocket), and the policy's whole `act` (observation built from the env's batch, images
resized to 224x224, then `infer`). Prints median and p95 milliseconds per call for the
language rows (two 224x224 images) and the video rows (plus 32 demo frames), side by side;
asserts nothing. Target (issue 13): the client adds <= 10 ms a call.

    python scripts/bench_openpi.py [--calls 200]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from baselines.pi05.fake_server import FakeOpenpiServer  # noqa: E402
from baselines.pi05.inputs import DemoFrames, Prompt  # noqa: E402
from baselines.pi05.served import ServedPi05Policy  # noqa: E402
from roboreel.policies.base import EnvSpec  # noqa: E402

CHUNK = np.zeros((50, 8), np.float32)


def stats(ms: list[float]) -> str:
    a = np.asarray(ms)
    return f"{np.median(a):7.2f} {np.percentile(a, 95):7.2f}"


def bench(policy: ServedPi05Policy, obs: dict, calls: int) -> tuple[list[float], list[float]]:
    """Client overhead per call: raw infer and the whole act, each minus the server's own time."""
    raw, full = [], []
    observation = policy.observation(obs, 0, 0)
    for _ in range(calls):
        t0 = time.perf_counter()
        reply = policy.client().infer(observation)
        raw.append(1000 * (time.perf_counter() - t0) - reply["server_timing"]["infer_ms"])
        t0 = time.perf_counter()
        policy.act(obs, np.array([0]))
        full.append(1000 * (time.perf_counter() - t0) - reply["server_timing"]["infer_ms"])
    return raw, full


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--calls", type=int, default=200)
    args = ap.parse_args()
    spec = EnvSpec(num_envs=1, action_low=-np.ones(8), action_high=np.ones(8), proprio_dim=36,
                   cameras=("front", "hand"), image_size=(224, 224), device="cpu", control_freq=30)
    rng = np.random.default_rng(0)
    obs = {"proprio": rng.normal(size=(1, 36)).astype(np.float32),
           "images": {c: rng.integers(0, 255, (1, 224, 224, 3), dtype=np.uint8) for c in ("front", "hand")}}
    demo = rng.integers(0, 255, (32, 224, 224, 3), dtype=np.uint8)
    print(f"{'row':<34} {'infer med':>9} {'p95':>7}   {'act med':>7} {'p95':>7}   (ms over the server's own time)")
    with FakeOpenpiServer(lambda o: {"actions": CHUNK}, lifetime_s=600) as srv:
        for label, frames in (("language (2 images 224x224)", None), ("video (+ 32 demo frames 224x224)", demo)):
            policy = ServedPi05Policy(uri=srv.uri, prompt=Prompt(), demo=DemoFrames() if frames is not None else None)
            policy.setup(spec)
            policy.episodes[0] = {"prompt": "complete the task"} | (
                {"frames": frames, "frame_ids": np.arange(32)} if frames is not None else {})
            raw, full = bench(policy, obs, args.calls)
            print(f"{label:<34} {stats(raw)}   {stats(full)}")
            policy.close()
    print("target: <= 10 ms a call added by the client")


if __name__ == "__main__":
    main()
