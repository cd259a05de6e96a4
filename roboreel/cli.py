"""`key=value` arguments for roboreel's small command-line tools (banks, collect)."""

from __future__ import annotations


def parse_key_values(args: list[str], keys: dict, usage: str = "") -> dict:
    """Parse ``key=value`` arguments typed by `keys` (a type, or "bool" for true/false).

    Raises SystemExit naming the bad argument, the known keys and the usage text.
    """
    out = {}
    for arg in args:
        key, sep, value = arg.partition("=")
        if not sep or key not in keys:
            raise SystemExit(f"bad argument {arg!r}: expected key=value with key in {sorted(keys)}\n{usage}")
        kind = keys[key]
        if kind == "bool":
            if value.lower() not in ("true", "false"):
                raise SystemExit(f"{key} must be true or false, got {value!r}")
            out[key] = value.lower() == "true"
        else:
            try:
                out[key] = kind(value)
            except ValueError:
                raise SystemExit(f"{key} must be {kind.__name__}, got {value!r}") from None
    return out
