"""Paired robot data from the command line.

    python -m roboreel.collect task=pick_cube distract=false n=100 [width=512 height=512] [out=<dir>]
        records successful oracle trajectories (resumable: run it again to go on).
    python -m roboreel.collect export <collected dir> <lerobot root> [repo_id=roboreel/<task>-<cond>]
        writes them into a new local LeRobot dataset (needs the optional lerobot extra).
"""

from __future__ import annotations

import sys

COLLECT_KEYS = {"task": str, "distract": "bool", "n": int, "width": int, "height": int, "out": str,
                "max_attempts": int}
EXPORT_KEYS = {"repo_id": str}


def parse_options(args: list[str], keys: dict) -> dict:
    """``key=value`` arguments, typed by `keys` ("bool" takes true or false)."""
    out = {}
    for arg in args:
        key, sep, value = arg.partition("=")
        if not sep or key not in keys:
            raise SystemExit(f"bad argument {arg!r}: expected key=value with key in {sorted(keys)}\n{__doc__}")
        kind = keys[key]
        if kind == "bool":
            if value.lower() not in ("true", "false"):
                raise SystemExit(f"{key} must be true or false, got {value!r}")
            out[key] = value.lower() == "true"
        else:
            out[key] = kind(value)
    return out


def main(argv: list[str]) -> None:
    """Dispatch to `collect` or, with ``export`` first, to `export_lerobot`."""
    if argv and argv[0] == "export":
        positional = [a for a in argv[1:] if "=" not in a]
        if len(positional) != 2:
            raise SystemExit(__doc__)
        from roboreel.collect.lerobot_export import export_lerobot

        opts = parse_options([a for a in argv[1:] if "=" in a], EXPORT_KEYS)
        print(f"LeRobot dataset written to {export_lerobot(*positional, **opts)}")
        return
    opts = parse_options(argv, COLLECT_KEYS)
    if "task" not in opts:
        raise SystemExit(f"task=<id> is required\n{__doc__}")
    from roboreel.collect.record import collect

    collect(opts.pop("task"), **opts)


if __name__ == "__main__":
    main(sys.argv[1:])
