"""Policy and task metadata for the tables: display names, families, row order.

Where each fact comes from, first match wins:

* policy: ``<results_dir>/<label>/<policy>/policy.json`` (written by the runner), then
  ``conf/policy/<name>.yaml``, then defaults (display name = the id, family
  ``reference`` for oracle / random / zero, else ``implicit``);
* task column header: ``conf/task/<task>.yaml`` key ``display_name`` (two lines split by
  LaTeX's ``\\\\``), then the id title-cased and split before its last word.

Display names are LaTeX (``$\\pi_{0.5}$``, ``~\\cite{pi05}`` pass through); see
``roboreel.results.latex.escape_latex`` for the characters that are escaped.
"""

from __future__ import annotations

import json
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml

# scripted: rows that read what a learned row reads and act by script (video_watcher, the observation
# check's positive control), tested against random and their own shuffled cell like a learned row.
# external: checkpoints trained outside this project (policy=lerobot), not one of the paper's rows.
FAMILIES = ("explicit", "implicit", "pose_defined", "scripted", "external", "reference")
REFERENCE_POLICIES = frozenset({"oracle", "random", "zero"})
# Connectives stay lower-case in a title, as in the paper's "Bowl in Plate".
_SMALL_WORDS = frozenset({"a", "an", "and", "in", "into", "of", "on", "onto", "the", "to"})
_GREEK = {"pi": "π", "alpha": "α", "beta": "β", "gamma": "γ", "delta": "δ", "mu": "μ"}


@dataclass(frozen=True)
class PolicyMeta:
    """What a table needs to know about one policy.

    Attributes:
        name: the policy id (folder name under the suite label).
        display_name: the row label, LaTeX.
        family: one of ``FAMILIES`` (an unknown family forms its own group).
        order: row order within the family (lower first); ``None`` sorts last.
        tasks: the task ids the policy can attempt, or ``None`` for all tasks.
        reuses: suite -> the suite whose records stand for its cells (a policy that trains on
            nothing: SeeDo's ED cells are its WD cells), or ``None``.
    """

    name: str
    display_name: str
    family: str
    order: float | None = None
    tasks: tuple[str, ...] | None = None
    family_source: str | None = None  # where the family was read (None: nothing said it)
    reuses: dict | None = None


def default_conf_dirs() -> tuple[Path, ...]:
    """The config folders searched for policy and task YAML.

    Returns:
        The repository's ``conf/`` (beside the ``roboreel`` package) and the packaged
        ``roboreel/conf/``, in that order; missing folders are harmless.
    """
    package_dir = Path(__file__).resolve().parents[1]
    return (package_dir.parent / "conf", package_dir / "conf")


def read_yaml_keys(path: Path, keys: Sequence[str]) -> dict:
    """Read top-level keys from a YAML config (the only place YAML is read here).

    Hydra configs packaged as ``# @package _global_`` keep their keys under
    ``policy:`` or ``task:``; those are looked up too.

    Args:
        path: the YAML file.
        keys: keys wanted.

    Returns:
        The keys found, as plain Python values; an unreadable file gives ``{}``.
    """
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as err:
        warnings.warn(f"cannot read {path}: {err}", stacklevel=2)
        return {}
    if not isinstance(data, dict):
        return {}
    nested = [v for k, v in data.items() if k in ("policy", "task") and isinstance(v, dict)]
    found = {}
    for key in keys:
        for source in (data, *nested):
            if key in source:
                found[key] = source[key]
                break
    return found


def _find_yaml(group: str, name: str, conf_dirs: Sequence[Path]) -> Path | None:
    for conf_dir in conf_dirs:
        path = Path(conf_dir) / group / f"{name}.yaml"
        if path.is_file():
            return path
    return None


def _policy_fields(label_dir: Path, name: str, conf_dirs: Sequence[Path]) -> dict:
    meta_path = label_dir / name / "policy.json"
    if meta_path.is_file():
        try:
            return json.loads(meta_path.read_text())
        except (OSError, json.JSONDecodeError) as err:
            warnings.warn(f"ignoring unreadable {meta_path}: {err}", stacklevel=3)
    yaml_path = _find_yaml("policy", name, conf_dirs)
    if yaml_path is None:
        return {}
    return read_yaml_keys(yaml_path, ("display_name", "family", "order", "tasks", "reuses"))


def read_policy_meta(label_dir: Path, name: str, conf_dirs: Sequence[Path]) -> PolicyMeta:
    """Find a policy's display name, family, order and attemptable tasks.

    Args:
        label_dir: ``<results_dir>/<label>``.
        name: the policy id.
        conf_dirs: config folders to search for ``policy/<name>.yaml``.

    Returns:
        The policy's metadata, with defaults for what no source gives.
    """
    fields = _policy_fields(label_dir, name, conf_dirs)
    default_family = "reference" if name in REFERENCE_POLICIES else "implicit"
    family = str(fields.get("family") or default_family)
    if family not in FAMILIES:
        warnings.warn(f"policy {name!r}: unknown family {family!r}", stacklevel=2)
    tasks = fields.get("tasks")
    if tasks is not None and not isinstance(tasks, list | tuple):
        # An unresolved interpolation or a typo: better "all tasks" than a wrong N/A.
        warnings.warn(f"policy {name!r}: tasks {tasks!r} is not a list; using all", stacklevel=2)
        tasks = None
    order = fields.get("order")
    return PolicyMeta(
        name=name,
        display_name=str(fields.get("display_name") or escape_id(name)),
        family=family,
        order=float(order) if isinstance(order, int | float) else None,
        tasks=tuple(str(t) for t in tasks) if tasks is not None else None,
        family_source="metadata" if fields.get("family") else None,
        reuses={str(k): str(v) for k, v in fields["reuses"].items()} if isinstance(fields.get("reuses"), dict) else None,
    )


def escape_id(name: str) -> str:
    """Turn an id into LaTeX text (its underscores escaped)."""
    return name.replace("_", r"\_")


def task_header_lines(task: str, conf_dirs: Sequence[Path]) -> tuple[str, ...]:
    """The task's column header, as lines of plain text.

    Args:
        task: the task id, e.g. ``bowl_in_plate``.
        conf_dirs: config folders to search for ``task/<task>.yaml``.

    Returns:
        One or two lines, e.g. ``("Bowl in", "Plate")``.
    """
    path = _find_yaml("task", task, conf_dirs)
    display = read_yaml_keys(path, ("display_name",)).get("display_name") if path else None
    if isinstance(display, str) and display.strip():
        # "\\" is LaTeX's break; a YAML author who wrote "Pick\\Cube" in double quotes
        # leaves a single backslash, and a newline is accepted as well.
        return tuple(p.strip() for p in re.split(r"\\+|\n", display) if p.strip())
    words = task.split("_")
    titled = [w if (i and w in _SMALL_WORDS) else w.capitalize() for i, w in enumerate(words)]
    if len(titled) == 1:
        return (titled[0],)
    return (" ".join(titled[:-1]), titled[-1])


def plain_text(latex: str) -> str:
    """A readable plain-text version of a LaTeX display name (console, chart legends).

    Args:
        latex: e.g. ``Vid. Cond. $\\pi_{0.5}$~\\cite{pi05} (Uniform)``.

    Returns:
        e.g. ``Vid. Cond. π0.5 (Uniform)``.
    """
    latex = re.sub(r"~?\\cite[tp]?\{[^}]*\}", "", latex)
    parts = latex.split("$")
    for i, part in enumerate(parts):
        if i % 2:  # inside math: keep Greek letters, drop sub/superscript syntax
            part = re.sub(r"\\([A-Za-z]+)", lambda m: _GREEK.get(m.group(1), ""), part)
            part = re.sub(r"[_^{}]", "", part)
        else:
            part = re.sub(r"\\([_&%#$])", r"\1", part).replace("~", " ")
            part = re.sub(r"\\[A-Za-z]+|[{}]", "", part)
        parts[i] = part
    return re.sub(r"\s+", " ", "".join(parts)).strip()
