"""``python -m roboreel.results <results_dir> [--runs 3]``: re-aggregate and print tables.

``python -m roboreel.results compare <results_dir> LABEL/A LABEL/B``: the paired exact test
of A against B on the same bank entries, per task and pooled.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from roboreel.results.aggregate import aggregate_results
from roboreel.results.frame import RecordError
from roboreel.results.tables import format_table_text


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Parse the command line."""
    parser = argparse.ArgumentParser(
        prog="python -m roboreel.results",
        description="Re-aggregate every suite label under a results folder: writes "
        "<label>/table.csv, table.tex and chart.png/pdf, and prints each table.",
    )
    parser.add_argument(
        "results_dir", type=Path, help="folder holding <label>/<policy>/<task>/run<K>.jsonl"
    )
    parser.add_argument("--runs", type=int, default=3, help="expected runs per cell (eval.runs)")
    parser.add_argument("--rollouts", type=int, default=20, help="expected rollouts per run (eval.rollouts)")
    parser.add_argument(
        "--label",
        action="append",
        dest="labels",
        metavar="LABEL",
        help="aggregate only this label or table (repeatable)",
    )
    parser.add_argument("--no-charts", action="store_true", help="skip chart.png / chart.pdf")
    parser.add_argument("--manifest", action="store_true",
                        help="also write manifest.json (config hashes, bank digests, record digests)")
    return parser.parse_args(argv)


def compare_main(argv: list[str]) -> int:
    """`compare <results_dir> A B [--runs 3]`: print the paired test table."""
    from roboreel.results.compare import compare

    parser = argparse.ArgumentParser(prog="python -m roboreel.results compare",
                                     description="Paired exact (McNemar) test of A > B on the same bank entries.")
    parser.add_argument("results_dir", type=Path)
    parser.add_argument("a", help="LABEL/POLICY, e.g. ND/vid2robot")
    parser.add_argument("b", help="LABEL/POLICY, e.g. ND/random or ND-shuffled/vid2robot")
    parser.add_argument("--runs", type=int, default=3, help="runs 0 .. runs-1 are compared")
    args = parser.parse_args(argv)
    try:
        table = compare(args.results_dir, args.a, args.b, args.runs)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"{args.a} vs {args.b}: one-sided exact McNemar test (A > B), rollouts paired by bank entry")
    print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit status (1 when no records are found)."""
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "compare":
        return compare_main(argv[1:])
    args = parse_args(argv)
    if not args.results_dir.is_dir():
        print(f"error: {args.results_dir} is not a folder", file=sys.stderr)
        return 2
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            frames = aggregate_results(
                args.results_dir, args.runs, args.labels, args.rollouts, charts=not args.no_charts,
                compile_pdf=not args.no_charts,
            )
        except RecordError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
    if args.manifest:
        from roboreel.results.manifest import write_manifest

        print(f"manifest -> {write_manifest(args.results_dir)}")
    for warning in caught:  # one readable line each, not Python's source-line format
        print(f"warning: {warning.message}", file=sys.stderr)
    if not frames:
        print(f"no records found under {args.results_dir}", file=sys.stderr)
        return 1
    for table, frame in frames.items():
        print(f"== {table} ({args.results_dir / table / 'table.csv'}) ==")
        print(format_table_text(frame))
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
