"""``python -m roboreel.results <results_dir> [--runs 3]``: re-aggregate and print tables."""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from roboreel.results.aggregate import aggregate_results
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
    parser.add_argument(
        "--label",
        action="append",
        dest="labels",
        metavar="LABEL",
        help="aggregate only this label or table (repeatable)",
    )
    parser.add_argument("--no-charts", action="store_true", help="skip chart.png / chart.pdf")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit status (1 when no records are found)."""
    args = parse_args(argv)
    if not args.results_dir.is_dir():
        print(f"error: {args.results_dir} is not a folder", file=sys.stderr)
        return 2
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        frames = aggregate_results(
            args.results_dir, args.runs, args.labels, charts=not args.no_charts
        )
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
