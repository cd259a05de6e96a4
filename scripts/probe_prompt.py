"""Does a Vid2Robot checkpoint's action read its prompt? Two probes, printed side by side.

1. Teacher-forced, on batches of its own training data (drawn as training draws them, no
   augmentation): each sample's action cross-entropy with its own prompt and with a prompt
   of another task in the batch. A decoder that ignores the prompt has a gap near zero.
2. The first decision from one start: for bank entries of the first task, the chunk the
   policy answers shown a video of each task (the policy class the runner evaluates, on the
   real env), against the oracle's: how far apart are the two answers, and which task's
   first motion is each nearer to (the oracle's first chunk of each task from the same start,
   whose scenes are shared: `roboreel.tasks.cube`).

    python scripts/probe_prompt.py CHECKPOINT --data-root D [--tasks pick_cube,push_cube] [--batches 20] [--entries 10] [--out FILE]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
import torch

os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")


def teacher_forced(ckpt: dict, data_root: str, batches: int, batch_size: int) -> dict:
    """Mean per-sample cross-entropy under the own and another task's prompt, on training batches."""
    from omegaconf import OmegaConf

    from baselines.vid2robot.learner import discretize, other_task_clips, per_sample_ce
    from roboreel.protocol.worker import build
    from roboreel.training.data import TrainingSet

    cfg = OmegaConf.create(ckpt["config"])
    learner = build(cfg.policy.learner)
    net = learner_net(ckpt)
    data = TrainingSet.load(cfg.suite, list(ckpt["tasks"]), data_root, learner.cameras, learner.image_size,
                            learner.prompt_camera, cfg.train.max_episodes, cfg.train.demo_ids)
    data = data.without_idle(cfg.train.idle_tolerance)
    rng, own, other = np.random.default_rng(1), [], []
    for _ in range(batches):
        b = data.sample(rng, batch_size, net.state_frames, net.chunk, net.prompt_frames,
                        prompts_per_task=learner.prompts_per_task, state_stride=net.chunk)
        swap = torch.from_numpy(other_task_clips(b["prompt_index"], b["task_index"], rng))
        with torch.no_grad():
            clip_lat, _ = net.encode_prompt(torch.from_numpy(b["prompt"]))
            state_lat, _ = net.encode_state([torch.from_numpy(b["state"][c]) for c in learner.cameras])
            proprio = torch.from_numpy(b["proprio"])
            ref = net.action_reference(proprio)
            target = discretize(torch.from_numpy(b["actions"]) - ref[:, None], net.bin_low, net.bin_high, net.bins)
            keep = swap >= 0
            for index, sink in ((torch.from_numpy(b["prompt_index"]), own), (swap, other)):
                logits = net.action_logits(clip_lat[index[keep]], state_lat[keep], net.normalise_proprio(proprio[keep]))
                sink.append(per_sample_ce(logits, target[keep]))
    own_ce, other_ce = torch.cat(own), torch.cat(other)
    gap = other_ce - own_ce
    return dict(samples=len(gap), own=float(own_ce.mean()), other=float(other_ce.mean()), gap=float(gap.mean()),
                gap_positive=float((gap > 0).float().mean()))


def learner_net(ckpt: dict):
    from baselines.vid2robot.learner import build_net

    args = ckpt["model_args"]
    net = build_net(args["net"], args["cameras"], ckpt["tasks"], ckpt["stats"])
    net.load_state_dict((ckpt.get("ema") or {}).get("model") or ckpt["model"])
    return net.eval()


def first_decisions(path: str, ckpt: dict, data_root: str, entries: int, tasks: list[str]) -> list[dict]:
    """Per bank entry of the first task: the policy's first chunk shown each task's video, and the oracles'."""
    from baselines.vid2robot.policy import Vid2RobotPolicy
    from roboreel.banks import EvaluationBank
    from roboreel.demos.dataset import DemoDataset
    from roboreel.policies.base import Episode
    from roboreel.protocol.simenvs import CPUEnvs
    from roboreel.tasks import make_env

    sig = ckpt["signature"]
    policy = Vid2RobotPolicy(path, name=ckpt["config"]["policy"]["name"], decoding="expectation")
    cams = tuple(policy.cameras)
    w, h = sig["camera_size"]
    envs = CPUEnvs([make_env(tasks[0], cameras=cams, camera_width=w, camera_height=h, sensors_on_demand=True)], cams)
    spec = envs.spec(tasks[0], 280)
    policy.setup(spec)
    bank = EvaluationBank(task=tasks[0], distract=False)
    demos = {t: DemoDataset(Path(data_root) / "human", t, "ND", split=list(range(80, 80 + entries))) for t in tasks}
    oracle = oracle_first_chunks(tasks, bank, entries, policy.net.chunk)
    rows = []
    for e in range(entries):
        entry = bank.entry(e)
        answers = {}
        for t in tasks:
            envs.restore([0], [entry])
            ep = Episode(task=tasks[0], description="", demo=demos[t][e], action_space=spec.action_space(), seed=entry.seed)
            policy.reset([ep], np.asarray([0]))
            obs = envs.observe([0], policy.observations, envs.qpos_action(0)[None])
            answers[t] = policy.act(obs, np.asarray([0]))[0]
        rows.append(dict(entry=e, answers=answers, oracle={t: c[e] for t, c in oracle.items()}))
    envs.close()
    return rows


def oracle_first_chunks(tasks, bank, entries: int, chunk: int) -> dict:
    """Each task's oracle, from the first task's bank entries (the scene is shared): its first `chunk` actions."""
    from roboreel.banks import restore
    from roboreel.policies.base import Episode
    from roboreel.policies.oracle import OraclePolicy
    from roboreel.tasks import make_env

    out = {}
    for t in tasks:
        env = make_env(t)
        chunks = []
        for e in range(entries):
            entry = bank.entry(e)
            restore(env, entry)
            pol = OraclePolicy()
            pol.reset(Episode(task=t, description="", demo=None, action_space=env.action_space, seed=entry.seed,
                              env=env.unwrapped))
            acts = []
            while len(acts) < chunk:
                a = np.atleast_2d(pol.act({}))
                for row in a[: chunk - len(acts)]:
                    acts.append(row)
                    env.step(row)
            chunks.append(np.stack(acts))
        out[t] = chunks
        env.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--data-root", required=True)
    ap.add_argument("--batches", type=int, default=20)
    ap.add_argument("--batch-size", type=int, default=32)
    ap.add_argument("--entries", type=int, default=10)
    ap.add_argument("--tasks", default="pick_cube,push_cube", help="two tasks sharing their scenes (the first's bank)")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    from roboreel.training.checkpoint import load

    ckpt = load(args.checkpoint)
    lines = [f"# python scripts/probe_prompt.py {args.checkpoint} (step {ckpt['step']}, tasks {list(ckpt['tasks'])})"]
    tf = teacher_forced(ckpt, args.data_root, args.batches, args.batch_size)
    lines.append(f"1. teacher-forced on {tf['samples']} training samples: action CE own prompt {tf['own']:.4f}, "
                 f"another task's {tf['other']:.4f}, gap {tf['gap']:+.4f} (positive in {100 * tf['gap_positive']:.0f} %)")
    tasks = args.tasks.split(",")
    rows = first_decisions(args.checkpoint, ckpt, args.data_root, args.entries, tasks)
    lines.append(f"2. first chunk from {len(rows)} {tasks[0]} bank entries, shown each task's video (rad, mean |a - b| "
                 "over the arm's 7 joints and the chunk)")
    lines.append(f"{'entry':>5s} {'policy: ' + ' vs '.join(tasks):>32s} {'oracles: ' + ' vs '.join(tasks):>32s}  "
                 "nearer oracle (shown " + ", ".join(tasks) + ")")
    for r in rows:
        a, o = r["answers"], r["oracle"]
        apart = np.abs(a[tasks[0]][:, :7] - a[tasks[1]][:, :7]).mean()
        oracle_apart = np.abs(o[tasks[0]][:, :7] - o[tasks[1]][:, :7]).mean()
        nearer = [min(tasks, key=lambda t, s=s: np.abs(a[s][:, :7] - o[t][:, :7]).mean()) for s in tasks]
        lines.append(f"{r['entry']:5d} {apart:32.4f} {oracle_apart:32.4f}  {', '.join(nearer)}")
    print("\n".join(lines))
    if args.out:
        with open(args.out, "a") as f:
            f.write("\n".join(lines) + "\n\n")


if __name__ == "__main__":
    main()
