"""Each table as the paper prints it: a complete ``table*`` float, compiled where TeX is.

``table_float.tex`` is ``table.tex`` (the bare tabular and its notes) inside a ``table*``
with the paper's caption for its suite (what the rows were trained on and where they
were evaluated), the criterion, the protocol and the presets of the learned rows, and
the paper's ``\\label``. With ``pdflatex`` present it is compiled into ``table.pdf``
(cropped to the float), and with poppler's ``pdftoppm`` into ``table.png``.
"""

from __future__ import annotations

import logging
import shutil
import subprocess
import tempfile
from pathlib import Path

import pandas as pd

from roboreel.results.latex import escape_latex
from roboreel.results.tables import STATUS_EVALUATED, split_label

log = logging.getLogger("roboreel")

# The paper's captions and labels, per suite (its appendix tables; PD: its PointPolicy figure).
CAPTIONS = {
    "ND": (r"Experiment results on the ND Suite($\spadesuit$).",
           "Models are grouped by transfer pathway. All models are trained on all tasks using $80$ human "
           "demonstration videos without distractions and $100$ robot trajectories collected in environments "
           "without distractions. This table reports results for the evaluation configuration where both the "
           "environment and demonstration contain no distractions.",
           "tab:no_distraction_training_no_distraction_eval_per_task"),
    "WD": (r"Experiment results on Learning from Observation test suite with distractions($\heartsuit$).",
           "Models are grouped by transfer pathway. All models are trained on all tasks using $80$ human "
           "demonstration videos and $100$ robot trajectories collected in environments with distractions. "
           "This table reports results for the evaluation configuration where both the environment and "
           "demonstration contain distractions.",
           "tab:with_distraction_training_with_distraction_eval_per_task"),
    "ED": (r"Experiment results on the ED test suit($\clubsuit$).",
           "Models are grouped by transfer pathway. All models are trained on all tasks using $80$ human "
           "demonstration videos and $100$ robot trajectories collected in environments without distraction. "
           "This table reports results for the evaluation configuration where both the environment and "
           "demonstration contain distractions.",
           "tab:no_distraction_training_with_distraction_eval_per_task"),
    "PD": (r"Experiment results of PointPolicy on the keypoint-based test suite ($\diamondsuit$).",
           "A different individual model is trained for each task, on the keypoint tracks of all $100$ PD human "
           "videos (calibrated cameras); no video is shown at evaluation. The table reports the evaluation "
           "configurations without and with distractions in the environment.",
           "tab:keypoint"),
}
DOCUMENT = r"""\documentclass{article}
\usepackage{booktabs,multirow,makecell,graphicx,bm,xcolor}
\usepackage[active,tightpage,floats]{preview}
\setlength{\PreviewBorder}{4pt}
\begin{document}
\input{table_float.tex}
\end{document}
"""


def caption_text(frame: pd.DataFrame, table: str, expected_rollouts: int) -> tuple[str, str]:
    """The float's caption and label for a table frame (`table`: ND, PD, ND-strict, ...)."""
    suite = split_label(table)[0].split("-")[0]
    title, body, label = CAPTIONS.get(suite, (f"Experiment results on the {escape_latex(suite)} suite.", "", f"tab:{suite}"))
    modifiers = table.split("-")[1:]
    runs = int(frame["expected_runs"].iloc[0])
    parts = [rf"\textbf{{{title}}}", body,
             rf"Each cell is the mean $\pm$ SEM over {runs} evaluation runs of {expected_rollouts} rollouts "
             r"(SEM: sample standard deviation over the runs$/\sqrt{n}$), in percent.",
             _criterion_sentence(frame), _preset_sentence(frame)]
    if runs < 3 or expected_rollouts < 20:
        parts.append(r"\emph{Smoke table}: not the paper's protocol of $3 \times 20$ rollouts per cell.")
    return " ".join(p for p in parts if p), label + "".join(f"_{m}" for m in modifiers)


def _criterion_sentence(frame: pd.DataFrame) -> str:
    criteria = sorted({c for v in frame["criterion"].dropna() for c in str(v).split(",")})
    return f"Success criterion: {escape_latex(', '.join(criteria))} (see the notes)." if criteria else ""


def _preset_sentence(frame: pd.DataFrame) -> str:
    evaluated = frame[(frame["status"] == STATUS_EVALUATED) | frame["not_run"].notna()]
    learned = evaluated.drop_duplicates("policy")
    presets = [f"{escape_latex(str(r.display_name))}: {escape_latex(str(r.preset))} preset"
               for r in learned.itertuples() if isinstance(r.preset, str) and r.preset]
    if presets:
        return "Learned rows not at the paper's size: " + "; ".join(presets) + "."
    return "Learned rows at the paper's sizes." if learned["weights"].notna().any() else ""


def render_float(frame: pd.DataFrame, table: str, tabular: str, expected_rollouts: int) -> str:
    """``table_float.tex``: `tabular` (the ``table.tex`` text) in a captioned, labelled ``table*``."""
    caption, label = caption_text(frame, table, expected_rollouts)
    return "\n".join([f"% Written by roboreel.results ({table}); regenerate, do not edit.",
                      r"\begin{table*}[t]", r"\centering", r"\scriptsize", tabular.rstrip("\n"),
                      rf"\caption{{{caption}}}", rf"\label{{{label}}}", r"\end{table*}", ""])


class TableCompileError(RuntimeError):
    """pdflatex failed on a table: the message quotes its error lines."""


def compile_table(out_dir: Path) -> list[Path]:
    """Compile ``out_dir/table_float.tex`` into ``table.pdf`` and ``table.png``; [] without pdflatex."""
    if shutil.which("pdflatex") is None:
        log.info("pdflatex is not installed: %s/table_float.tex is not compiled", out_dir)
        return []
    with tempfile.TemporaryDirectory() as tmp:
        shutil.copy(out_dir / "table_float.tex", tmp)
        (Path(tmp) / "table.tex").write_text(DOCUMENT)
        proc = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "table.tex"], cwd=tmp,
                              capture_output=True, text=True, timeout=120)
        if proc.returncode != 0:
            errors = [line for line in proc.stdout.splitlines() if line.startswith("!") or line.startswith("l.")]
            raise TableCompileError(f"{out_dir}/table_float.tex does not compile: {' '.join(errors[:6])}")
        shutil.copy(Path(tmp) / "table.pdf", out_dir / "table.pdf")
    written = [out_dir / "table.pdf"]
    if shutil.which("pdftoppm"):
        subprocess.run(["pdftoppm", "-png", "-r", "200", "-singlefile", "table.pdf", "table"], cwd=out_dir,
                       check=True, capture_output=True, timeout=120)
        written.append(out_dir / "table.png")
    return written


__all__ = ["CAPTIONS", "TableCompileError", "caption_text", "compile_table", "render_float"]
