"""`manifest.json` beside committed tables: what made every number, so it can be re-made.

For each table: its labels, and per cell (label/policy/task) the config hashes, the bank
digests and the code versions its records name, and the sha256 of every record file. A
test re-aggregates the committed records and compares the tables byte for byte, and checks
each record file against its digest here.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
from pathlib import Path

from roboreel.results.frame import read_records, record_files
from roboreel.results.tables import find_labels, group_labels

MANIFEST = "manifest.json"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def code_commit(repo: Path | None = None) -> str | None:
    """The checkout's commit (with `+dirty` when it has uncommitted changes), or None outside git.

    Changes under `results/` do not count: a run rewrites its committed table there after
    every cell, and that must not mark its own later records dirty (measured: it did).
    """
    repo = repo or Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True,
                              check=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no", "--",
                                ".", ":(exclude)results"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("+dirty" if dirty else "")


def build_manifest(results_dir: str | Path) -> dict:
    """The manifest of every table under `results_dir` (see the module docstring)."""
    results_dir = Path(results_dir)
    tables = {}
    for table, labels in group_labels(find_labels(results_dir)).items():
        cells = {}
        for path in record_files(results_dir, labels):
            label, policy, task = path.parts[-4:-1]
            cell = cells.setdefault(f"{label}/{policy}/{task}", {"config_hashes": set(), "bank_sha256": set(),
                                                                "code": set(), "files": {}})
            cell["files"][path.name] = _sha256(path)
            for line in path.read_text().splitlines():
                rec = json.loads(line)
                versions = rec.get("versions") or {}
                cell["config_hashes"].add(rec.get("config_hash"))
                cell["bank_sha256"].add(versions.get("bank_sha256"))
                cell["code"].add(versions.get("code_commit") or f"roboreel {versions.get('roboreel')}")
        n = len(read_records(results_dir, labels))
        tables[table] = {
            "labels": labels, "rollouts": n,
            "cells": {k: {key: sorted(v, key=str) if isinstance(v, set) else v for key, v in c.items()}
                      for k, c in sorted(cells.items())},
        }
    return {"written_at_commit": code_commit(), "tables": tables}


def write_manifest(results_dir: str | Path) -> Path:
    path = Path(results_dir) / MANIFEST
    path.write_text(json.dumps(build_manifest(results_dir), indent=1, sort_keys=True) + "\n")
    return path


def check_manifest(results_dir: str | Path) -> list[str]:
    """Differences between the record files and the manifest (empty: they agree)."""
    results_dir = Path(results_dir)
    saved = json.loads((results_dir / MANIFEST).read_text())
    problems = []
    for entry in saved["tables"].values():
        for cell, info in entry["cells"].items():
            for name, digest in info["files"].items():
                path = results_dir / cell / name
                if not path.is_file():
                    problems.append(f"{path}: listed in {MANIFEST} but missing")
                elif _sha256(path) != digest:
                    problems.append(f"{path}: changed since {MANIFEST} was written")
    listed = {f"{c}/{n}" for e in saved["tables"].values() for c, i in e["cells"].items() for n in i["files"]}
    for path in record_files(results_dir):
        if "/".join(path.parts[-4:]) not in listed:
            problems.append(f"{path}: not in {MANIFEST}")
    return problems
