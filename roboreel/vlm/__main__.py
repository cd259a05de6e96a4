"""Fill the VLM answer cache ahead of a sweep.

    python -m roboreel.vlm annotate suite=ND task=pick_cube [split=all|train|eval] [ids=80-99]
                                    [save=true [force=true]] [vlm.endpoint.base_url=URL] ...
    python -m roboreel.vlm instruct suite=ED task=open_lid vlm.instruct.client.model=NAME
    python -m roboreel.vlm plan suite=WD task=bowl_in_plate      (SeeDo; the scene's object names)

The rest of the line is Hydra overrides of `conf/config.yaml` (the suite, the task, data.root,
vlm.*), so the cache is filled with exactly the config a sweep reads. Training videos (ids
0-79) come from the suite's training condition, evaluation videos (80-99) from its demo
condition (ED: trained on ND, shown WD). `save=true` also writes each demo's keyframes.json
(never over ground truth without `force=true`). Exit status 1 if any video failed.
"""

from __future__ import annotations

import os
import sys

from roboreel.cli import parse_key_values

STEPS = ("annotate", "instruct", "plan")
OWN_KEYS = {"split": str, "ids": str, "save": "bool", "force": "bool"}


def compose(overrides: list[str]):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from roboreel.collect.lerobot_export import conf_dir
    from roboreel.config import register_configs

    register_configs()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        return hydra_compose("config", overrides=overrides)


def selection(cfg, split: str, ids: str | None) -> list[tuple[str, list[int]]]:
    """(condition, ids) pairs: the suite's training and/or evaluation videos."""
    from roboreel.demos.layout import parse_ids, split_ids

    if split not in ("train", "eval", "all"):
        raise SystemExit(f"split must be train, eval or all, got {split!r}")
    wanted = set(parse_ids(ids)) if ids else set(range(100))
    out = []
    for part, condition in (("train", cfg.suite.train_condition), ("eval", cfg.suite.demo_condition)):
        chosen = [i for i in split_ids(part) if i in wanted]
        if split in (part, "all") and chosen and condition:
            out.append((condition, chosen))
    return out


def scene_objects(cfg) -> list[str]:
    """The task objects' names (the plan vocabulary), from the task's env built once, unrendered."""
    from roboreel.tasks import make_env

    env = make_env(cfg.task.id, env_kwargs=dict(cfg.task.get("env_kwargs") or {}))
    try:
        return list(env.unwrapped.task_objects)
    finally:
        env.close()


def ask(step: str, worker, demo, cfg, objects):
    if step == "annotate":
        return worker.annotate(demo, cfg.task.description)
    return worker.plan(demo, objects) if step == "plan" else worker.instruct(demo)


def run(step: str, cfg, opts: dict) -> int:
    from hydra.utils import instantiate
    from tqdm import tqdm

    from roboreel.demos.dataset import DemoDataset
    from roboreel.demos.layout import DemoDataError
    from roboreel.vlm import VLMError, save_keyframes

    node = {"annotate": cfg.vlm.keyframes, "instruct": cfg.vlm.instruct, "plan": cfg.vlm.plan}[step]
    worker = instantiate(node)
    objects = scene_objects(cfg) if step == "plan" else None
    counts = {"cached": 0, "asked": 0, "failed": 0}
    for condition, ids in selection(cfg, opts.get("split", "all"), opts.get("ids")):
        try:
            data = DemoDataset(cfg.demos.root, cfg.task.id, condition, ids, [worker.camera])
        except DemoDataError as e:
            print(e, file=sys.stderr)
            return 1
        for demo in tqdm(data, desc=f"{step} {cfg.task.id}/{condition}", unit="video"):
            try:
                reply = ask(step, worker, demo, cfg, objects)
            except VLMError as e:
                counts["failed"] += 1
                tqdm.write(f"{condition}/{demo.demo_id:03d}: FAILED: {e}", file=sys.stderr)
                continue
            counts["cached" if reply.cached else "asked"] += 1
            if step == "annotate" and opts.get("save"):
                save_keyframes(demo, reply, force=opts.get("force", False))
    print(f"{step} {cfg.task.id} ({cfg.suite.name}): {counts['asked']} asked, "
          f"{counts['cached']} already cached, {counts['failed']} failed")
    return 1 if counts["failed"] else 0


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in STEPS:
        raise SystemExit(f"expected one of {', '.join(STEPS)} first\n{__doc__}")
    own = [a for a in argv[1:] if a.partition("=")[0] in OWN_KEYS]
    opts = parse_key_values(own, OWN_KEYS, __doc__)
    cfg = compose([a for a in argv[1:] if a not in own])
    return run(argv[0], cfg, opts)


if __name__ == "__main__":
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    sys.exit(main(sys.argv[1:]))
