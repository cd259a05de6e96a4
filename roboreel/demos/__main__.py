"""Command line for the demonstration data.

    python -m roboreel.demos check <root> <task> <condition> [--split eval] [--cameras front]
    python -m roboreel.demos synth task=<task> condition=<cond> ids=80-99

Each subcommand is one ``add_<name>(subparsers)`` function in `COMMANDS` that registers
its arguments and sets ``func``; ``func(args)`` returns the exit status.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from roboreel.demos.layout import (
    CAMERAS,
    DemoDataError,
    check_dataset,
    format_ids,
    parse_ids,
    split_ids,
)


def add_selection(p: argparse.ArgumentParser) -> None:
    """Arguments naming a set of demos: root, task, condition, split or ids."""
    p.add_argument("root", type=Path, help="dataset root (data.root)")
    p.add_argument("task")
    p.add_argument("condition", choices=["ND", "WD", "PD"])
    p.add_argument("--split", default="eval", choices=["train", "eval", "all"])
    p.add_argument(
        "--ids", default=None, help="explicit ids such as 80-99 or 3,5 (overrides --split)"
    )


def selected_ids(args: argparse.Namespace) -> list[int]:
    return parse_ids(args.ids) if args.ids else split_ids(args.split)


def run_check(args: argparse.Namespace) -> int:
    ids = selected_ids(args)
    cameras = args.cameras.split(",")
    try:
        check_dataset(
            args.root,
            args.task,
            args.condition,
            ids,
            cameras,
            depth=args.depth,
            keypoints=args.keypoints,
            calibration=args.calibration,
        )
    except DemoDataError as e:
        print(e, file=sys.stderr)
        return 1
    from roboreel.demos.dataset import DemoDataset

    data = DemoDataset(args.root, args.task, args.condition, ids, cameras, check=False)
    stand_in = sum(d.stand_in for d in data)
    print(
        f"OK: {len(ids)} demos of {args.task}/{args.condition} (ids {format_ids(ids)}), "
        f"cameras {','.join(cameras)}; {stand_in} stand-in, {len(ids) - stand_in} real"
    )
    leftovers = sorted(p.name for p in (args.root / args.task / args.condition).glob(".tmp-*"))
    if leftovers:
        print(f"note: {len(leftovers)} interrupted writes (.tmp-*) can be deleted: {leftovers[:5]}")
    return 0


def add_check(sub) -> None:
    p = sub.add_parser("check", help="verify that demos are complete on disk")
    add_selection(p)
    p.add_argument("--cameras", default="front", help=f"comma-separated, of {','.join(CAMERAS)}")
    p.add_argument("--depth", action="store_true", help="also require depth")
    p.add_argument("--keypoints", action="store_true", help="also require keypoints.npz")
    p.add_argument("--calibration", action="store_true", help="also require cameras.json")
    p.set_defaults(func=run_check)


SYNTH_KEYS = {
    "task": "task id (required)",
    "condition": "ND, WD or PD (required)",
    "ids": "demo ids such as 80-99 or 3,5 (default: the eval split)",
    "split": "train, eval or all (when ids= is not given)",
    "root": "dataset root to write (default: <data.root>/human of conf/config.yaml)",
    "data.root": "data.root as in run.py; demos go to <data.root>/human",
    "width": "frame width (default 128)",
    "height": "frame height (default 128)",
    "cameras": f"comma-separated, of {','.join(CAMERAS)} (default: all)",
    "depth": "true/false: write depth (default true)",
    "keypoints": "true/false: write keypoints.npz (default: only for PD)",
    "max_tries": "seeds tried per demo when the oracle fails (default 5)",
    "jobs": "processes rendering the missing demos (default 1; the same files as one process)",
}


def parse_synth_overrides(items: list[str]) -> dict:
    """``key=value`` overrides of `synth` -> the arguments of `synthesize` (ValueError if bad)."""
    from roboreel.demos.layout import check_cameras, check_condition
    from roboreel.demos.synth import STAND_IN_SIZE

    o: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or key not in SYNTH_KEYS:
            raise ValueError(f"bad override {item!r}; known keys: {', '.join(SYNTH_KEYS)}")
        o[key] = value
    if "task" not in o or "condition" not in o:
        raise ValueError("synth needs task=<task> and condition=<ND|WD|PD>")
    if "root" in o:
        root = Path(o["root"])
    else:
        from roboreel.config import DataConfig

        root = Path(o.get("data.root", DataConfig.root)) / "human"  # as demos.root in conf
    return dict(
        root=root.expanduser(),
        task=o["task"],
        condition=check_condition(o["condition"]),
        ids=parse_ids(o["ids"]) if "ids" in o else split_ids(o.get("split", "eval")),
        width=int(o.get("width", STAND_IN_SIZE[0])),
        height=int(o.get("height", STAND_IN_SIZE[1])),
        cameras=check_cameras(o.get("cameras", ",".join(CAMERAS)).split(",")),
        depth=parse_bool(o.get("depth", "true")),
        keypoints=parse_bool(o["keypoints"]) if "keypoints" in o else None,
        max_tries_per_demo=int(o.get("max_tries", 5)),
        jobs=int(o.get("jobs", 1)),
    )


def parse_bool(text: str) -> bool:
    if text.lower() not in ("true", "false", "1", "0", "yes", "no"):
        raise ValueError(f"expected true or false, got {text!r}")
    return text.lower() in ("true", "1", "yes")


def run_synth(args: argparse.Namespace) -> int:
    from roboreel.demos.synth import SynthesisError, synthesize

    try:
        kw = parse_synth_overrides(args.overrides)
    except ValueError as e:
        print(f"synth: {e}", file=sys.stderr)
        return 2
    where = f"{kw['task']}/{kw['condition']} ids {format_ids(kw['ids'])} under {kw['root']}"
    print(f"synth: stand-in demos {where}, {kw['width']}x{kw['height']}", flush=True)
    try:
        written = synthesize(**kw, log=lambda line: print(line, flush=True))
    except (SynthesisError, DemoDataError, ValueError, KeyError) as e:
        print(f"synth: {e}", file=sys.stderr)
        return 1
    print(f"synth: wrote {len(written)}, {len(kw['ids']) - len(written)} were complete")
    return 0


def add_synth(sub) -> None:
    keys = "; ".join(f"{k}: {v}" for k, v in SYNTH_KEYS.items())
    p = sub.add_parser(
        "synth", help="render stand-in demos from the simulator (resumable)", description=keys
    )
    p.add_argument("overrides", nargs="*", help="task=<task> condition=<cond> ids=80-99 ...")
    p.set_defaults(func=run_synth)


COMMANDS: dict[str, Callable] = {"check": add_check, "synth": add_synth}


def main(argv: list[str] | None = None) -> int:
    """Parse `argv` and run the chosen subcommand; returns the exit status."""
    parser = argparse.ArgumentParser(
        prog="python -m roboreel.demos", description=__doc__.split("\n")[0]
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for add in COMMANDS.values():
        add(sub)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
