"""Command line for the demonstration data.

    python -m roboreel.demos check <root> <task> <condition> [--split eval] [--cameras front]
    python -m roboreel.demos annotate <root> <task> <condition> --base-url URL --model NAME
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


def run_annotate(args: argparse.Namespace) -> int:
    from roboreel.demos.annotate import AnnotatorError, KeyframeAnnotator, save_keyframes
    from roboreel.demos.dataset import DemoDataset

    annotator = KeyframeAnnotator(
        base_url=args.base_url,
        model=args.model,
        api_key_env=args.api_key_env,
        timeout_s=args.timeout,
        camera=args.camera,
        cache_dir=args.cache_dir,
    )
    description = args.description or args.task.replace("_", " ")
    failures = 0
    try:
        data = DemoDataset(args.root, args.task, args.condition, selected_ids(args), [args.camera])
    except DemoDataError as e:
        print(e, file=sys.stderr)
        return 1
    for demo in data:
        try:
            ann = annotator.annotate(demo, description)
        except AnnotatorError as e:
            failures += 1
            print(f"{demo.demo_id:03d}: FAILED: {e}", file=sys.stderr)
            continue
        saved = f" -> {save_keyframes(demo, ann, force=args.force)}" if args.save else ""
        print(
            f"{demo.demo_id:03d}: {ann.keyframes} ({'cached' if ann.cached else ann.source}){saved}"
        )
    return 1 if failures else 0


def add_annotate(sub) -> None:
    p = sub.add_parser("annotate", help="keyframes by a VLM (OpenAI-compatible endpoint)")
    add_selection(p)
    p.add_argument("--base-url", default=None, help="e.g. http://localhost:8000/v1")
    p.add_argument("--model", default="gpt-5.4-mini")
    p.add_argument("--api-key-env", default="OPENAI_API_KEY")
    p.add_argument("--timeout", type=float, default=120.0, help="seconds per request")
    p.add_argument("--camera", default="front")
    p.add_argument("--description", default=None, help="task description for the prompt")
    p.add_argument("--cache-dir", default=None, help="cache answers here, not in demo folders")
    p.add_argument("--save", action="store_true", help="also write keyframes.json")
    p.add_argument("--force", action="store_true", help="with --save, replace ground truth")
    p.set_defaults(func=run_annotate)


def run_synth(args: argparse.Namespace) -> int:
    print("synth: not available yet (the stand-in generator lands in roboreel/demos/synth.py)")
    return 2


def add_synth(sub) -> None:
    p = sub.add_parser("synth", help="render stand-in demos from the simulator")
    p.add_argument("overrides", nargs="*", help="task=<task> condition=<cond> ids=80-99 ...")
    p.set_defaults(func=run_synth)


COMMANDS: dict[str, Callable] = {"check": add_check, "annotate": add_annotate, "synth": add_synth}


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
