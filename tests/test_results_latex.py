"""table.tex of roboreel.results: the paper's shape, marking rules, marks, escaping."""

import json
import shutil
import subprocess

import pandas as pd
import pytest

from roboreel.results import aggregate_results
from roboreel.results.latex import column_marks, escape_latex
from roboreel.results.metadata import plain_text, read_policy_meta, task_header_lines


def _write_run(root, label, policy, task, run, successes, n=20, **extra):
    path = root / label / policy / task / f"run{run}.jsonl"
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as file:
        for i in range(n):
            record = {
                "task": task,
                "suite": label,
                "policy": policy,
                "run": run,
                "rollout": i,
                "success": i < successes,
                **extra,
            }
            file.write(json.dumps(record) + "\n")


def _write_policy(root, label, name, family, order=0, tasks=None, display_name=None):
    folder = root / label / name
    folder.mkdir(parents=True, exist_ok=True)
    meta = {
        "name": name,
        "display_name": display_name or name.upper(),
        "family": family,
        "order": order,
        "tasks": tasks,
    }
    (folder / "policy.json").write_text(json.dumps(meta))


def _cell(root, label, policy, task, successes_per_run, **extra):
    for run, successes in enumerate(successes_per_run):
        _write_run(root, label, policy, task, run, successes, **extra)


def _block(rows):
    return pd.DataFrame(
        [
            {"label": "ND", "policy": p, "family": f, "task": t, "mean": m, "status": "evaluated"}
            for p, f, t, m in rows
        ]
    )


def test_column_best_and_family_best():
    block = _block(
        [
            ("a", "explicit", "t", 40.0),
            ("b", "explicit", "t", 10.0),
            ("c", "implicit", "t", 60.0),
            ("d", "implicit", "t", 20.0),
        ]
    )
    assert column_marks(block) == {("c", "t"): "best", ("a", "t"): "family"}


def test_ties_are_all_marked_as_displayed():
    block = _block(
        [
            ("a", "explicit", "t", 50.0),
            ("b", "implicit", "t", 50.0),
            ("c", "implicit", "t", 50.04),  # shows as 50.0: a tie too
            ("d", "explicit", "u", 30.0),
            ("e", "explicit", "u", 30.0),
            ("f", "implicit", "u", 70.0),
        ]
    )
    marks = column_marks(block)
    assert marks == {
        ("a", "t"): "best",
        ("b", "t"): "best",
        ("c", "t"): "best",
        ("d", "u"): "family",
        ("e", "u"): "family",
        ("f", "u"): "best",
    }


def test_zero_column_and_zero_family_get_no_marks():
    block = _block(
        [
            ("a", "explicit", "t", 0.0),
            ("b", "implicit", "t", 0.0),
            ("a", "explicit", "u", 0.0),
            ("b", "implicit", "u", 10.0),
        ]
    )
    assert column_marks(block) == {("b", "u"): "best"}


def test_reference_rows_take_no_part():
    block = _block(
        [
            ("oracle", "reference", "t", 100.0),
            ("random", "reference", "t", 0.0),
            ("a", "explicit", "t", 30.0),
            ("b", "implicit", "t", 20.0),
        ]
    )
    assert column_marks(block) == {("a", "t"): "best", ("b", "t"): "family"}


def test_escape_rule_keeps_latex_and_escapes_plain_text():
    assert escape_latex("zero_action") == r"zero\_action"
    assert escape_latex("A & B 50%") == r"A \& B 50\%"
    assert escape_latex(r"VLM + $\pi_{0.5}$~\cite{pi_05}") == r"VLM + $\pi_{0.5}$~\cite{pi_05}"
    assert escape_latex(r"already\_escaped") == r"already\_escaped"
    assert (
        plain_text(r"Vid. Cond. $\pi_{0.5}$~\cite{pi05} (Uniform)") == "Vid. Cond. π0.5 (Uniform)"
    )


def test_metadata_fallbacks(tmp_path):
    conf = tmp_path / "conf"
    (conf / "task").mkdir(parents=True)
    (conf / "policy").mkdir()
    (conf / "task" / "toys_in_drawer.yaml").write_text("display_name: 'Toy in\\\\Drawer'\n")
    (conf / "policy" / "seedo.yaml").write_text(
        "display_name: SeeDo\nfamily: explicit\norder: 2\ntasks: [bowl_in_plate]\n"
    )
    assert task_header_lines("toys_in_drawer", [conf]) == ("Toy in", "Drawer")
    assert task_header_lines("bowl_in_plate", [conf]) == ("Bowl in", "Plate")
    assert task_header_lines("push_cube", []) == ("Push", "Cube")
    seedo = read_policy_meta(tmp_path / "ND", "seedo", [conf])
    assert (seedo.display_name, seedo.family, seedo.order, seedo.tasks) == (
        "SeeDo",
        "explicit",
        2.0,
        ("bowl_in_plate",),
    )
    oracle = read_policy_meta(tmp_path / "ND", "oracle", [conf])
    assert (oracle.display_name, oracle.family, oracle.tasks) == ("oracle", "reference", None)
    other = read_policy_meta(tmp_path / "ND", "my_policy", [conf])
    assert (other.display_name, other.family) == (r"my\_policy", "implicit")


@pytest.fixture
def nd_results(tmp_path):
    """An ND folder in the paper's shape: two families, a reference row, N/A, gaps."""
    root = tmp_path / "results"
    _write_policy(root, "ND", "seedo", "explicit", 0, ["bowl_in_plate"], r"SeeDo~\cite{seedo}")
    _write_policy(root, "ND", "vlm_pi05", "explicit", 1, None, r"VLM + $\pi_{0.5}$")
    _write_policy(root, "ND", "vid2robot", "implicit", 0, None, "Vid2Robot")
    _write_policy(root, "ND", "oracle", "reference", 0, None, "Oracle")
    _cell(root, "ND", "seedo", "bowl_in_plate", [20, 20, 19])  # 98.3 +- 1.7, column best
    _cell(root, "ND", "vlm_pi05", "bowl_in_plate", [2, 4, 3])
    _cell(root, "ND", "vlm_pi05", "close_drawer", [10, 12])  # incomplete: 2 of 3 runs
    _cell(root, "ND", "vid2robot", "bowl_in_plate", [6, 6, 6], demo_stand_in=True)
    _cell(root, "ND", "vid2robot", "close_drawer", [0, 0, 0], failure_reason="policy_error")
    _cell(
        root,
        "ND",
        "oracle",
        "bowl_in_plate",
        [20, 20, 20],
        versions={"roboreel": "0.1.0", "robot_visuals": "lowpoly"},
    )
    _cell(root, "ND", "oracle", "close_drawer", [20, 20, 20])
    return root


def test_table_tex_has_the_paper_shape(nd_results):
    aggregate_results(nd_results, charts=False, conf_dirs=[nd_results / "no-conf"])
    tex = (nd_results / "ND" / "table.tex").read_text()
    assert r"\providecommand{\best}[1]{\textcolor{red}{\bm{#1}}}" in tex
    assert r"\resizebox{\textwidth}{!}{%" in tex
    assert r"\begin{tabular}{c|c|cc}" in tex
    assert r"Model Family & Model & \makecell{Bowl in\\Plate} & \makecell{Close\\Drawer} \\" in tex
    explicit = r"\multirow{2}{*}{\makecell{\textbf{Explicit}\\\textbf{Representation}}}"
    implicit = r"\multirow{1}{*}{\makecell{\textbf{Implicit Representation}}}"  # one row: one line
    reference = r"\multirow{1}{*}{\makecell{\textbf{Reference}}}"
    positions = [tex.index(s) for s in (explicit, "SeeDo", "VLM +", implicit, reference)]
    assert positions == sorted(positions)
    assert tex.count(r"\midrule") == 3  # under the header, and between the three groups
    assert r"\toprule" in tex and r"\bottomrule" in tex


def test_table_tex_cells_and_footnotes(nd_results):
    aggregate_results(nd_results, charts=False, conf_dirs=[nd_results / "no-conf"])
    tex = (nd_results / "ND" / "table.tex").read_text()
    rows = [line.strip() for line in tex.splitlines() if line.strip().startswith("& $")]
    seedo, vlm, vid2robot, oracle = rows
    assert seedo == r"& $\best{98.3 \pm 1.7}$ & N/A \\"
    # The explicit family's best in bowl_in_plate is the column best: vlm is unmarked.
    assert vlm.startswith(r"& $15.0 \pm 2.9$ & ")
    # close_drawer: vlm has 2 of 3 runs (50, 60) and is still the column best.
    assert vlm.endswith(r"& ${\best{55.0 \pm 5.0}}^{\dagger}$ \\")
    assert r"$\bm{30.0 \pm 0.0}$" in vid2robot
    assert r"${0.0 \pm 0.0}^{\ddagger}$" in vid2robot
    assert r"$100.0 \pm 0.0$ & $100.0 \pm 0.0$" in oracle  # reference: never marked
    assert r"$^\dagger$ Incomplete (not exactly 3 runs of their full rollouts" in tex
    assert "run 2 missing" in tex
    assert r"$^\ddagger$ 60 rollouts ended in an error" in tex
    assert "stand-in demonstrations, not the real human videos." in tex
    assert "Robot rendered with its collision meshes as visuals." in tex


def test_a_reason_shared_by_cells_is_said_once(tmp_path):
    root = tmp_path / "results"
    for name, order in (("vid2robot", 0), ("uniskill", 1)):
        _write_policy(root, "ND", name, "implicit", order, None, name.title())
        for task in ("bowl_in_plate", "close_drawer", "pick_cube"):
            _cell(root, "ND", name, task, [1], n=2)  # a smoke run: one run of 2 rollouts
    aggregate_results(root, charts=False, conf_dirs=[root / "no-conf"])
    tex = (root / "ND" / "table.tex").read_text()
    assert tex.count("run 1 missing") == 1 and "every cell, run 1 missing; run 2 missing; run 0 has 2 of 20 rollouts." in tex
    for name in ("uniskill", "vid2robot"):  # now complete on pick_cube
        shutil.rmtree(root / "ND" / name / "pick_cube")
        _cell(root, "ND", name, "pick_cube", [1, 1, 1])
    aggregate_results(root, charts=False, conf_dirs=[root / "no-conf"])
    tex = (root / "ND" / "table.tex").read_text()
    assert (r"Vid2Robot on bowl\_in\_plate, close\_drawer; Uniskill on bowl\_in\_plate, close\_drawer: run 1 missing"
            in tex)
    header = (root / "ND" / "table.csv").read_text().splitlines()[0].split(",")
    assert header[header.index("expected_runs") + 1] == "expected_rollouts"


def test_a_preset_note_only_for_rows_that_have_one(tmp_path):
    """A learned row's preset and weights are footnoted; a reference row beside it (no preset) is not."""
    _write_policy(tmp_path, "PD-clean", "tiny", "pose_defined")
    _write_policy(tmp_path, "PD-clean", "random", "reference", display_name="Random")
    _cell(tmp_path, "PD-clean", "tiny", "pick_cube", [5, 5, 5], preset="tiny",
          versions={"policy_checkpoint_sha256": "ab" * 32, "policy_weights": "random init"})
    _cell(tmp_path, "PD-clean", "random", "pick_cube", [1, 1, 1], preset=None)
    aggregate_results(tmp_path, charts=False)
    tex = (tmp_path / "PD" / "table.tex").read_text()  # the PD settings share one table
    assert "TINY: the tiny preset, not the paper's size; trained here from random init." in tex
    assert "Random:" not in tex and "nan" not in tex


def test_an_external_checkpoint_is_its_own_group_and_not_called_a_paper_preset(tmp_path):
    _write_policy(tmp_path, "ND", "lerobot", "external", display_name="ACT (LeRobot)")
    _write_policy(tmp_path, "ND", "vid2robot", "implicit")
    _cell(tmp_path, "ND", "lerobot", "pick_cube", [5, 5, 5], preset="external",
          versions={"policy_checkpoint_sha256": "ab" * 32, "policy_weights": "act/pretrained_model"})
    _cell(tmp_path, "ND", "vid2robot", "pick_cube", [4, 4, 4])
    aggregate_results(tmp_path, charts=False)
    tex = (tmp_path / "ND" / "table.tex").read_text()
    assert tex.index("Implicit") < tex.index(r"\textbf{External}") < tex.index("ACT (LeRobot)")
    assert "ACT (LeRobot): trained outside this project, not a paper row; weights: act/pretrained\\_model." in tex


def test_missing_cell_shows_dashes(tmp_path):
    _write_policy(tmp_path, "WD", "a", "implicit")
    _write_policy(tmp_path, "WD", "b", "implicit", tasks=["pick_cube"])
    _cell(tmp_path, "WD", "a", "pick_cube", [5, 5, 5])
    _cell(tmp_path, "WD", "b", "pick_cube", [4, 4, 4])
    _cell(tmp_path, "WD", "b", "push_cube", [3])  # records beat the declared task list
    aggregate_results(tmp_path, charts=False)
    frame = pd.read_csv(tmp_path / "WD" / "table.csv")
    status = frame.set_index(["policy", "task"])["status"].to_dict()
    assert status == {
        ("a", "pick_cube"): "evaluated",
        ("a", "push_cube"): "missing",
        ("b", "pick_cube"): "evaluated",
        ("b", "push_cube"): "evaluated",
    }
    tex = (tmp_path / "WD" / "table.tex").read_text()
    assert r"& $\best{25.0 \pm 0.0}$ & -- \\" in tex


def _compile(tex_path, work_dir):
    document = (
        "\\documentclass{article}\n"
        "\\usepackage{booktabs,multirow,makecell,graphicx,bm,xcolor}\n"
        "\\begin{document}\n\\begin{table*}\\centering\n"
        f"\\input{{{tex_path.as_posix()}}}\n\\caption{{Results.}}\n\\end{{table*}}\n"
        "\\end{document}\n"
    )
    (work_dir / "main.tex").write_text(document)
    return subprocess.run(
        ["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "main.tex"],
        cwd=work_dir,
        capture_output=True,
        text=True,
        timeout=60,
    )


@pytest.mark.skipif(shutil.which("pdflatex") is None, reason="pdflatex is not installed")
def test_table_tex_compiles_in_a_plain_article(nd_results, tmp_path):
    _write_policy(nd_results, "PD-clean", "point_policy", "pose_defined")
    _write_policy(nd_results, "PD-distract", "point_policy", "pose_defined")
    _cell(nd_results, "PD-clean", "point_policy", "push_cube", [15, 16, 14])
    _cell(nd_results, "PD-distract", "point_policy", "push_cube", [9, 8])
    aggregate_results(nd_results, charts=False)
    for table in ("ND", "PD"):
        work_dir = tmp_path / f"tex-{table}"
        work_dir.mkdir()
        result = _compile(nd_results / table / "table.tex", work_dir)
        assert result.returncode == 0, result.stdout[-3000:]
        assert (work_dir / "main.pdf").stat().st_size > 0
