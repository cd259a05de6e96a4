"""`python -m roboreel.banks build task=pick_cube distract=false size=300` (resumable).

Also: `python -m roboreel.banks list` prints the manifest; `python -m roboreel.banks relog
task=pick_cube distract=false` writes the attempts log of the seeds built before logs were kept
(each seed attempted again; the bank is checked, never changed).
"""

from __future__ import annotations

import sys

from roboreel.banks.bank import bank_distractor_version, read_manifest
from roboreel.banks.build import build_bank, relog_bank, stale_reason
from roboreel.cli import parse_key_values

BUILD_KEYS = {"task": str, "distract": "bool", "size": int, "data_dir": str, "fresh": "bool", "max_attempts": int}


def _parse(args: list[str]) -> dict:
    out = parse_key_values(args, BUILD_KEYS, __doc__)
    if "task" not in out:
        raise SystemExit("task=<id> is required")
    return out


def main(argv: list[str]) -> None:
    if not argv or argv[0] not in ("build", "list", "relog"):
        raise SystemExit(__doc__)
    if argv[0] == "list":
        from roboreel.tasks import TASKS

        for key, meta in read_manifest().items():
            placement = f" placement v{bank_distractor_version(meta)}" if meta["distract"] else ""
            stale = stale_reason(meta, TASKS.get(meta["task"]).ENV_VERSION, meta["distract"])
            print(f"{key:28s} {meta['entries']:4d} entries ({meta['attempted']} attempted) "
                  f"env v{meta['env_version']}{placement}" + (f"  STALE: {stale}" if stale else ""))
        return
    opts = _parse(argv[1:])
    if argv[0] == "relog":
        unknown = set(opts) - {"task", "distract", "data_dir"}
        if unknown:
            raise SystemExit(f"relog takes task=, distract= and data_dir=, not {', '.join(sorted(unknown))}")
        out = relog_bank(opts["task"], opts.get("distract", False), opts.get("data_dir"))
        print(out)
        if out["disagree"]:
            raise SystemExit(f"bank seeds not reproduced (unsolved, or another state): {out['disagree']}")
        return
    build_bank(opts.pop("task"), opts.pop("distract", False), **opts)


if __name__ == "__main__":
    main(sys.argv[1:])
