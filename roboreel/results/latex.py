"""``table.tex`` in the paper's shape (booktabs, ``c|c|c...``, rows grouped by family).

Marking, per column and per setting: the best value over non-reference rows is
``\\best`` (red bold); a family's best, when it is not the column's best, is ``\\bm``
(bold); ties are all marked; a column whose best is 0.0 and a family whose best is 0.0
get no mark. Values compare as displayed (one decimal). Reference rows (oracle, random,
zero) sit in their own group at the bottom and take no part. Incomplete cells count.

The file defines ``\\best`` with ``\\providecommand`` and otherwise needs only booktabs,
multirow, makecell, graphicx, bm and xcolor, so it can be ``\\input`` into a table float.

Escaping rule: a display name is LaTeX, so math (``$\\pi_{0.5}$``), commands
(``~\\cite{pi05}``) and braces pass through untouched; only ``_ & % #`` standing at the
top level outside math and not already escaped are escaped, so a plain id such as
``zero_action`` or a name like ``A & B`` works as well.
"""

from __future__ import annotations

import math

import pandas as pd

from roboreel.results.stats import round_1
from roboreel.results.tables import (
    SHOWN,
    STATUS_EVALUATED,
    STATUS_MISSING,
    STATUS_NA,
    failed_test,
    family_rank,
    split_label,
)

MACROS = r"\providecommand{\best}[1]{\textcolor{red}{\bm{#1}}}"
FAMILY_TITLES = {
    "explicit": ("Explicit", "Representation"),
    "implicit": ("Implicit", "Representation"),
    "pose_defined": ("Pose", "Defined"),
    "scripted": ("Scripted",),
    "external": ("External",),
    "reference": ("Reference",),
}
SETTING_TITLES = {"clean": "Without distractors", "distract": "With distractors"}
STAND_IN_NOTE = (
    "Evaluated with simulator-rendered stand-in demonstrations, not the real human videos."
)
LOWPOLY_NOTE = "Robot rendered with its collision meshes as visuals."
CRITERION_NOTES = {
    "paper": "Success criterion: paper (the paper's task table, plus the conditions each task sheet "
             "names where a measured exploit forced them: the grasp for Pick Cube, resting objects, "
             "the basket upright and in place).",
    "strict": "Success criterion: strict (objects at rest, upright and in place, drawers shut to within "
              "2 cm, the toaster lever held 0.5 s, the arm no longer moving fast; see each task sheet).",
}
DEMO_NOTES = {
    "shuffled": "Demo ablation: each rollout was shown the same-numbered evaluation video of another task.",
    "blank": "Demo ablation: each rollout was shown a black video as long as its paired demonstration.",
}
CHANCE_NOTE = (r"$^\S$ Not above the random policy on the same bank entries (one-sided exact McNemar "
               r"test on the discordant rollouts, $p \geq 0.05$).")
SHUFFLED_NOTE = (r"$^\P$ Not above its own shuffled-demo run (each rollout shown another task's video) on the "
                 r"same bank entries (the same test): not shown to learn from the demonstration.")
SHOWN_NOTE = (r"[$x$]: $x$\% of the rollouts shown another task's video did that task (its success under the run's "
              "criterion, on the final state), over those the scene could judge.")
_ESCAPED = frozenset("_&%#")
_TEXT_ESCAPES = {"\\": r"\textbackslash{}", "{": r"\{", "}": r"\}", "$": r"\$", "&": r"\&", "%": r"\%", "#": r"\#",
                 "_": r"\_", "^": r"\^{}", "~": r"\~{}"}


def escape_latex(text: str) -> str:
    """Escape ``_ & % #`` outside math and braces, leaving LaTeX markup as it is.

    Args:
        text: a display name, e.g. ``zero_action`` or ``VLM + $\\pi_{0.5}$~\\cite{pi05}``.

    Returns:
        Text safe in a tabular cell, e.g. ``zero\\_action``.
    """
    out, depth, in_math, previous = [], 0, False, ""
    for char in text:
        if previous == "\\":
            out.append(char)  # an escaped character or a command's first letter
            previous = "" if char == "\\" else char
            continue
        if char == "$":
            in_math = not in_math
        elif char == "{":
            depth += 1
        elif char == "}":
            depth = max(0, depth - 1)
        elif char in _ESCAPED and depth == 0 and not in_math:
            out.append("\\")
        out.append(char)
        previous = char
    return "".join(out)


def column_marks(block: pd.DataFrame) -> dict[tuple[str, str], str]:
    """Which cells of one setting are marked.

    Args:
        block: the table frame's rows of one label.

    Returns:
        ``(policy, task) -> "best" | "family"`` for the marked cells.
    """
    scored = block[(block["status"] == STATUS_EVALUATED) & (block["family"] != "reference")]
    shown = scored["mean"].map(lambda m: float(round_1(m)))
    marks: dict[tuple[str, str], str] = {}
    for task, index in scored.groupby("task").groups.items():
        top = shown[index].max()
        if not top > 0:
            continue
        for in_family in scored.loc[index].groupby("family").groups.values():
            family_top = shown[in_family].max()
            if not family_top > 0:
                continue
            kind = "best" if family_top == top else "family"
            for i in in_family:
                if shown[i] == family_top:
                    marks[(scored.at[i, "policy"], task)] = kind
    return marks


def cell_latex(row: pd.Series, mark: str | None = None) -> str:
    """One cell: ``$98.3 \\pm 1.7$``, marked, with ``^{\\dagger}`` / ``^{\\ddagger}``, and for a shuffled
    cell whose records judge the shown task, ``\\,[x]``: the percent that did it.

    Args:
        row: the cell's row of the table frame.
        mark: ``"best"``, ``"family"`` or ``None``.

    Returns:
        The cell's LaTeX; ``N/A`` or ``--`` for cells without records.
    """
    if row["status"] == STATUS_NA:
        return "N/A"
    if row["status"] == STATUS_MISSING:
        return "--"
    body = round_1(row["mean"])
    if not math.isnan(row["sem"]):
        body += rf" \pm {round_1(row['sem'])}"
    if not math.isnan(row.get("seed_sd", math.nan)):  # a table over training seeds (roboreel.results.training_seeds)
        body += rf"\;(\pm {round_1(row['seed_sd'])})"
    if mark == "best":
        body = rf"\best{{{body}}}"
    elif mark == "family":
        body = rf"\bm{{{body}}}"
    marks = ("" if row["complete"] else r"\dagger") + (r"\ddagger" if row["n_errors"] else "")
    marks += r"\S" if failed_test(row, "above_chance") else ""
    marks += r"\P" if failed_test(row, "above_shuffled") else ""
    cell = f"${{{body}}}^{{{marks}}}$" if marks else f"${body}$"
    shown = row.get(SHOWN)
    return cell if shown is None or pd.isna(shown) else rf"{cell}\,[{shown:.1f}]"


def _family_label(family: str, n_rows: int) -> str:
    words = FAMILY_TITLES.get(family) or tuple(family.replace("_", " ").title().split())
    if n_rows < len(words):  # a title of more lines than its rows would run into the next row
        words = (" ".join(words),)
    cell = r"\\".join(rf"\textbf{{{escape_latex(w)}}}" for w in words)
    return rf"\multirow{{{n_rows}}}{{*}}{{\makecell{{{cell}}}}}"


def _block_lines(block: pd.DataFrame, tasks: list[str]) -> list[str]:
    marks = column_marks(block)
    families = sorted(block["family"].unique(), key=lambda f: (family_rank(f), f))
    lines: list[str] = []
    for number, family in enumerate(families):
        rows = block[block["family"] == family]
        policies = list(dict.fromkeys(rows["policy"]))  # the frame's display order
        lines.append(r"\midrule" if number else "")
        for position, policy in enumerate(policies):
            cells = rows[rows["policy"] == policy].set_index("task")
            values = [cell_latex(cells.loc[t], marks.get((policy, t))) for t in tasks]
            lead = _family_label(family, len(policies)) if position == 0 else ""
            name = escape_latex(str(cells["display_name"].iloc[0]))
            # No blank lines: the paragraph break they make is not wanted inside a tabular.
            lines += [lead] if lead else []
            lines.append(f"    & {name}\n    & " + " & ".join(values) + r" \\")
    return [line for line in lines if line]


def _header_lines(frame: pd.DataFrame, tasks: list[str]) -> list[str]:
    headers = frame.drop_duplicates("task").set_index("task")["task_display"]
    cells = []
    for task in tasks:
        parts = [escape_latex(part) for part in str(headers[task]).split("\\\\")]
        cells.append(r"\makecell{" + "\\\\".join(parts) + "}")
    spec = "c|c|" + "c" * len(tasks)
    return [
        rf"\begin{{tabular}}{{{spec}}}",
        r"\toprule",
        "Model Family & Model & " + " & ".join(cells) + r" \\",
        r"\midrule",
    ]


def _caption_notes(frame: pd.DataFrame, expected_rollouts: int) -> list[str]:
    """What the table is: its criterion, its demo mode, and whether it is a smoke table."""
    evaluated = frame[frame["status"] == STATUS_EVALUATED]
    notes = []
    runs = int(frame["expected_runs"].iloc[0])
    if runs < 3 or expected_rollouts < 20:
        notes.append(rf"Smoke table: {runs} run{'s' if runs != 1 else ''} of {expected_rollouts} rollouts, "
                     r"not the protocol's $3 \times 20$.")
    for criterion in sorted({c for v in evaluated["criterion"].dropna() for c in str(v).split(",")}):
        notes.append(CRITERION_NOTES.get(criterion, f"Success criterion: {escape_latex(criterion)}."))
    if "seed_sd" in frame:
        seeds = sorted({int(s) for v in evaluated["seeds"].dropna() for s in str(v).split(",")})
        notes.append(rf"Over {len(seeds)} training seeds ({', '.join(map(str, seeds))}): each cell is the mean over "
                     r"seeds; $\pm s$ the evaluation SEM over runs, averaged over seeds; $(\pm t)$ the standard "
                     "deviation of the cell mean over seeds.")
    for mode in sorted({m for v in evaluated["demo_mode"].dropna() for m in str(v).split(",")}):
        if mode in DEMO_NOTES:
            notes.append(DEMO_NOTES[mode])
    return notes


def _footnotes(frame: pd.DataFrame) -> list[str]:
    evaluated = frame[frame["status"] == STATUS_EVALUATED]
    notes = []
    if not evaluated["complete"].all():
        runs = int(frame["expected_runs"].iloc[0])
        notes.append(
            rf"$^\dagger$ Incomplete (not exactly {runs} runs of their full rollouts; mean and SEM are over "
            f"the expected runs found): {_incomplete_reasons(evaluated)}."
        )
    if evaluated["sem"].isna().any():
        notes.append("A cell with a single run shows no SEM.")
    errors = int(evaluated["n_errors"].sum())
    if errors:
        notes.append(
            rf"$^\ddagger$ {errors} rollout{'s' if errors != 1 else ''} ended in an error "
            "(policy or environment) and count as failures."
        )
    if (evaluated["above_chance"] == False).any():  # noqa: E712  (None: not tested)
        notes.append(CHANCE_NOTE)
    if (evaluated["above_shuffled"] == False).any():  # noqa: E712
        notes.append(SHUFFLED_NOTE)
    if SHOWN in evaluated and evaluated[SHOWN].notna().any():
        notes.append(SHOWN_NOTE)
    if evaluated["n_stand_in"].sum():
        notes.append(STAND_IN_NOTE)
    if evaluated["robot_visuals"].fillna("").str.contains("lowpoly").any():
        notes.append(LOWPOLY_NOTE)
    notes += _learned_notes(evaluated)
    notes += _reused_notes(evaluated)
    notes += _not_run_notes(frame)
    return notes


def _incomplete_reasons(evaluated: pd.DataFrame) -> str:
    """Each reason once, with the cells it holds for: "every cell" where it holds for all of them,
    a row's name alone where it holds for all of that row's cells."""
    missing = evaluated[~evaluated["complete"].astype(bool)]
    parts = []
    for reason, cells in missing.groupby("incomplete", sort=False):
        if len(cells) == len(evaluated):
            parts.append(f"every cell, {reason}")
            continue
        where = []
        for name, row_cells in cells.groupby("display_name", sort=False):
            whole_row = len(row_cells) == int((evaluated["display_name"] == name).sum())
            tasks = "" if whole_row else " on " + ", ".join(escape_latex(str(t)) for t in row_cells["task"])
            where.append(escape_latex(str(name)) + tasks)
        parts.append(f"{'; '.join(where)}: {reason}")
    return "; ".join(parts)


def _not_run_notes(frame: pd.DataFrame) -> list[str]:
    """`--` cells whose jobs failed: one note per row and reason, naming the tasks."""
    if "not_run" not in frame:
        return []
    failed = frame[frame["not_run"].notna()]
    notes = []
    for name, rows in failed.groupby("display_name", sort=False):
        for reason, cells in rows.groupby(rows["not_run"].map(lambda r: r.split(": ", 1)[-1]), sort=False):
            tasks = ", ".join(escape_latex(str(t)) for t in cells["task"])
            notes.append(rf"-- Not run ({escape_latex(str(name))}; {tasks}): {_latex_text(reason).rstrip('.')}.")
    return notes


def _latex_text(text: str) -> str:
    """An error message as plain LaTeX text: every special character escaped, shortened."""
    text = text if len(text) <= 160 else text[:157] + "..."
    return "".join(_TEXT_ESCAPES.get(char, char) for char in text)


def _reused_notes(evaluated: pd.DataFrame) -> list[str]:
    """One note per row whose cells are its records of another suite (a policy that trains on nothing)."""
    if "reused_from" not in evaluated:
        return []
    reused = evaluated[evaluated["reused_from"].notna()]
    return [f"{escape_latex(str(name))}: trains on nothing, so its {escape_latex(str(rows['label'].iloc[0]))} cells are "
            f"its {escape_latex(str(rows['reused_from'].iloc[0]))} records (the same scenes and videos)."
            for name, rows in reused.groupby("display_name", sort=False)]


def _learned_notes(evaluated: pd.DataFrame) -> list[str]:
    """One note per learned row whose size or weights are not the paper's."""
    notes = []
    for name, rows in evaluated.groupby("display_name", sort=False):
        # a row without a preset or weights (a reference policy) reads NaN there, which is truthy
        preset = next((p for p in rows.get("preset", []) if isinstance(p, str) and p), None)
        weights = next((w for w in rows.get("weights", []) if isinstance(w, str) and w), None)
        parts = ([] if not preset else ["trained outside this project, not a paper row"] if preset == "external"
                 else [f"the {escape_latex(str(preset))} preset, not the paper's size"])
        if weights:
            parts.append(f"trained here from {escape_latex(str(weights))}" if weights == "random init"
                         else f"weights: {escape_latex(str(weights))}")
        if parts:
            notes.append(f"{escape_latex(str(name))}: " + "; ".join(parts) + ".")
    return notes


def render_latex(frame: pd.DataFrame, expected_rollouts: int = 20) -> str:
    """The ``table.tex`` text of one table frame.

    Args:
        frame: a table frame (``build_table_frame``); several labels become setting
            blocks, each under its own header row and marked on its own.

    Returns:
        LaTeX: the macro definitions, ``\\resizebox{\\textwidth}{!}{tabular}`` and
        footnotes in a ``\\footnotesize`` paragraph.
    """
    tasks = sorted(frame["task"].unique())
    labels = list(dict.fromkeys(frame["label"]))
    lines = [
        f"% Written by roboreel.results ({', '.join(labels)}); regenerate, do not edit.",
        MACROS,
    ]
    lines += [r"\resizebox{\textwidth}{!}{%", *_header_lines(frame, tasks)]
    for number, label in enumerate(labels):
        if len(labels) > 1:
            setting = split_label(label)[1]
            title = escape_latex(SETTING_TITLES.get(setting, label))
            lines += [r"\midrule"] if number else []
            lines += [
                rf"\multicolumn{{{len(tasks) + 2}}}{{c}}{{\textit{{{title}}}}} \\",
                r"\midrule",
            ]
        lines += _block_lines(frame[frame["label"] == label], tasks)
    lines += [r"\bottomrule", r"\end{tabular}%", "}"]
    notes = _caption_notes(frame, expected_rollouts) + _footnotes(frame)
    if notes:
        lines += [r"{\par\footnotesize", *(note + r"\par" for note in notes), "}"]
    return "\n".join(lines) + "\n"
