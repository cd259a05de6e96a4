"""Does a Vid2Robot checkpoint's action read its prompt? Two probes, printed side by side.

1. Teacher-forced, on batches of its own training data (drawn as training draws them, no
   augmentation): each sample's action cross-entropy with its own prompt and with a prompt
   of another task in the batch. A decoder that ignores the prompt has a gap near zero.
2. From one start: for bank entries of the first task, where the policy's hand is after the
   first `--steps` steps shown a video of each task (the policy class the runner evaluates, its
   chunks executed closed loop on the real env), against each task's oracle from the same start
   (the two tasks share their scenes: `roboreel.tasks.cube`): how far apart the two paths end,
   and which oracle's hand each is nearer to.

    python scripts/probe_prompt.py CHECKPOINT --data-root D [--tasks pick_cube,push_cube] [--steps 40] [--batches 20] [--entries 10] [--out FILE]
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
    from roboreel.config import build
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


def policy_paths(path: str, ckpt: dict, data_root: str, entries: int, tasks: list[str], steps: int) -> list[dict]:
    """Per bank entry of the first task: where the policy's hand is after `steps` steps shown each task's
    video (closed loop, its chunks executed), and where each task's oracle hand is from the same start."""
    from baselines.vid2robot.policy import Vid2RobotPolicy
    from roboreel.banks import EvaluationBank
    from roboreel.demos.dataset import DemoDataset
    from roboreel.policies.base import Episode
    from roboreel.protocol.simenvs import CPUEnvs
    from roboreel.tasks import make_env

    w, h = ckpt["signature"]["camera_size"]
    policy = Vid2RobotPolicy(path, name=ckpt["config"]["policy"]["name"], decoding="expectation")
    cams = tuple(policy.cameras)
    envs = CPUEnvs([make_env(tasks[0], cameras=cams, camera_width=w, camera_height=h, sensors_on_demand=True)], cams)
    spec = envs.spec(tasks[0], steps)
    policy.setup(spec)
    bank = EvaluationBank(task=tasks[0], distract=False)
    demos = {t: DemoDataset(Path(data_root) / "human", t, "ND", split=list(range(80, 80 + entries))) for t in tasks}
    oracle = oracle_hands(tasks, bank, entries, steps)
    rows = []
    for e in range(entries):
        entry, hands = bank.entry(e), {}
        for t in tasks:
            envs.restore([0], [entry])
            policy.reset([Episode(task=tasks[0], description="", demo=demos[t][80 + e], action_space=spec.action_space(),
                                  seed=entry.seed)], np.asarray([0]))
            prev, done = envs.qpos_action(0), 0
            while done < steps:
                obs = envs.observe([0], policy.observations, prev[None])
                chunk = policy.act(obs, np.asarray([0]))[0][: steps - done]
                for a in chunk:
                    envs.step_one(0, a)
                prev, done = chunk[-1], done + len(chunk)
            hands[t] = envs.envs[0].unwrapped.agent.tcp.pose.p[0].cpu().numpy().copy()
        rows.append(dict(entry=e, policy=hands, oracle={t: o[e] for t, o in oracle.items()}))
    envs.close()
    return rows


def oracle_hands(tasks, bank, entries: int, steps: int) -> dict:
    """Each task's oracle from the first task's bank entries (the scene is shared): its hand after `steps` steps."""
    from roboreel.banks import restore
    from roboreel.policies.base import Episode
    from roboreel.policies.oracle import OraclePolicy
    from roboreel.tasks import make_env

    out = {}
    for t in tasks:
        env, hands = make_env(t), []
        for e in range(entries):
            entry = bank.entry(e)
            restore(env, entry)
            pol = OraclePolicy()
            pol.reset(Episode(task=t, description="", demo=None, action_space=env.action_space, seed=entry.seed,
                              env=env.unwrapped))
            actions = []
            while len(actions) < steps:
                chunk = np.atleast_2d(pol.act({}))[: steps - len(actions)]
                actions += list(chunk)
                for a in chunk:
                    env.step(a)
            hands.append(env.unwrapped.agent.tcp.pose.p[0].cpu().numpy().copy())
        out[t] = hands
        env.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--data-root", required=True)
    ap.add_argument("--batches", type=int, default=20)
    ap.add_argument("--batch-size", type=int, default=32)
    ap.add_argument("--entries", type=int, default=10)
    ap.add_argument("--steps", type=int, default=40, help="probe 2: steps from the start")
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
    rows = policy_paths(args.checkpoint, ckpt, args.data_root, args.entries, tasks, args.steps)
    lines.append(f"2. the hand after {args.steps} steps from {len(rows)} {tasks[0]} bank entries, shown each task's video "
                 f"(cm apart; the oracles' from the same start)")
    lines.append(f"{'entry':>5s} {'policy ' + '-'.join(tasks):>24s} {'oracles ' + '-'.join(tasks):>24s}  "
                 f"nearer oracle shown {', '.join(tasks)}")
    nearer_own = 0
    for r in rows:
        p, o = r["policy"], r["oracle"]
        nearer = [min(tasks, key=lambda t, s=s: np.linalg.norm(p[s] - o[t])) for s in tasks]
        nearer_own += sum(n == s for n, s in zip(nearer, tasks, strict=True))
        lines.append(f"{r['entry']:5d} {100 * np.linalg.norm(p[tasks[0]] - p[tasks[1]]):24.1f} "
                     f"{100 * np.linalg.norm(o[tasks[0]] - o[tasks[1]]):24.1f}  {', '.join(nearer)}")
    lines.append(f"nearer the shown task's oracle: {nearer_own} of {2 * len(rows)}")
    print("\n".join(lines))
    if args.out:
        with open(args.out, "a") as f:
            f.write("\n".join(lines) + "\n\n")


if __name__ == "__main__":
    main()
