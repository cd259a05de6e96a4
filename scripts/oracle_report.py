"""Oracle report: success on fresh seeds, on its own bank entries, and process-to-process determinism.

Per task and distract setting: the oracle's success over N fresh seeds, mean solve time
and trajectory length next to the paper's mean oracle lengths, and its success when
replaying M bank entries. Fresh seeds are always run here, from 4,000,000: seeds no bank
ever admitted or rejected (the builder's attempt log gives the bank's admission rate
beside them, `build_admitted_pct`). Bank-replay figures come from the `policy=oracle`
records of the ND / WD suites when they hold M rollouts on the current bank; otherwise
the script replays entries spread over the whole bank, so a grown bank's new entries are
replayed too.
Writes `results/oracle/report.{md,csv}` and prints the table.

    python scripts/oracle_report.py [--seeds 50] [--bank 20] [--spread 20] [--tasks ...] [--determinism 10] [--jobs 2]
                                    [--criterion strict]

With --tasks, the rows of the other tasks already in report.csv are kept. With `--criterion
strict` every figure is read by the strict criterion (bank replays from the `ND-strict` /
`WD-strict` records) and the report is `report-strict.{md,csv}`.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")
REPO = Path(__file__).resolve().parents[1]
REPORT_SEED_START = 4_000_000  # fresh seeds: outside the bank, training and demo ranges
PROTOCOL_ENTRIES = 60  # entries 0-59: the paper's evaluation set (3 runs x 20)


def _solve(env, task):
    from roboreel.oracles import SOLVERS, PandaPlanner, run_solver

    t0 = time.perf_counter()
    res = run_solver(env, SOLVERS.get(task), PandaPlanner(env.unwrapped))
    return res["success"], res["steps"], time.perf_counter() - t0


def fresh_seeds(task: str, distract: bool, n: int, criterion: str = "paper") -> dict:
    """The oracle on the first `n` seeds from 4,000,000 that have a layout."""
    from roboreel.banks.build import settle
    from roboreel.tasks import make_env
    from roboreel.tasks.base import LayoutError

    env = make_env(task, distract=distract, criterion=criterion)
    outs, seed, no_layout = [], REPORT_SEED_START, 0
    while len(outs) < n:
        seed += 1
        try:
            env.reset(seed=seed, options=dict(reconfigure=True))
        except LayoutError:
            no_layout += 1
            continue
        settle(env)
        outs.append(_solve(env, task))
    env.close()
    rows = pd.DataFrame(outs, columns=["success", "steps", "solve_s"])
    return _fresh_stats(rows, no_layout, "run here, seeds 4,000,000+")


def build_admission(task: str, distract: bool) -> dict:
    """The bank's admission rate over the seeds with a layout in its attempts log (NaN without a log)."""
    from roboreel.banks.bank import DATA_DIR, bank_key
    from roboreel.banks.build import attempts_path

    path = attempts_path(DATA_DIR, bank_key(task, distract))
    if not path.exists():
        return dict(build_admitted_pct=float("nan"), build_attempts=0)
    log = pd.read_csv(path).drop_duplicates("seed", keep="last")  # a killed build redoes a seed
    laid = log[log.outcome != "no_layout"]
    return dict(build_admitted_pct=100.0 * float((laid.outcome == "admitted").mean()), build_attempts=len(laid))


def _fresh_stats(rows: pd.DataFrame, no_layout: int, source: str) -> dict:
    ok = rows[rows.success]
    return dict(fresh_success=100.0 * len(ok) / len(rows), fresh_n=len(rows),
                steps_mean=float(ok.steps.mean()) if len(ok) else float("nan"),
                steps_std=float(ok.steps.std(ddof=0)) if len(ok) else float("nan"),
                solve_s=float(rows.solve_s.mean()), no_layout_pct=100.0 * no_layout / (no_layout + len(rows)),
                fresh_source=source)


def bank_replay(task: str, distract: bool, m: int, start: int = 0, criterion: str = "paper") -> dict:
    """The oracle run here on `m` entries spread over entries `start` .. the bank's last."""
    from roboreel.banks import BankError, EvaluationBank, restore
    from roboreel.tasks import make_env

    try:
        bank = EvaluationBank(task, distract)
    except BankError:
        return dict(bank_success=float("nan"), bank_n=0, bank_source="no bank")
    env = make_env(task, distract=distract, criterion=criterion)
    # Spread over the whole bank, so entries appended by a later build are replayed too.
    picks = sorted({int(i) for i in np.linspace(start, len(bank) - 1, min(m, len(bank) - start))})
    wins = 0
    for i in picks:
        restore(env, bank.entry(i))
        wins += _solve(env, task)[0]
    env.close()
    return dict(bank_success=100.0 * wins / len(picks), bank_n=len(picks),
                bank_source=f"run here (entries {picks[0]}-{picks[-1]})")


def bank_from_records(task: str, distract: bool, m: int, results: Path, criterion: str = "paper") -> dict | None:
    """Bank replay from the suite's `policy=oracle` records on the current bank, if there are `m`."""
    from roboreel.banks import BankError, EvaluationBank

    try:
        bank = EvaluationBank(task, distract)
    except BankError:
        return None
    from omegaconf import OmegaConf

    from roboreel.protocol.identity import label_suffix

    suite = ("WD" if distract else "ND") + label_suffix(OmegaConf.create({"task": {"criterion": criterion}}))
    from roboreel.protocol.records import read_run_file

    recs = [r for f in sorted((results / suite / "oracle" / task).glob("run*.jsonl")) for r in read_run_file(f)]
    recs = [r for r in recs if r.error is None and _on_current_bank(r, bank)]
    if len(recs) < m:
        return None
    wins = sum(r.success for r in recs)
    return dict(bank_success=100.0 * wins / len(recs), bank_n=len(recs), bank_source=f"{suite} policy=oracle records")


def _on_current_bank(record: dict, bank) -> bool:
    """Whether a record's starting state is still the bank's entry (by entry digest; by file hash for older records)."""
    v = record.versions
    return bank.started_record(record) if "bank_entry_sha256" in v else v.get("bank_sha256") == bank.sha256


def one_process_outcomes(task: str, distract: bool, m: int, reverse: bool = False, criterion: str = "paper") -> list:
    """The oracle's outcome on the first `m` bank entries in a new process, in entry order."""
    order = f"reversed(range(min({m}, len(bank))))" if reverse else f"range(min({m}, len(bank)))"
    code = (
        "import json,sys\n"
        "from roboreel.banks import EvaluationBank, restore\n"
        "from roboreel.oracles import SOLVERS, PandaPlanner, run_solver\n"
        "from roboreel.tasks import make_env\n"
        f"env = make_env({task!r}, distract={distract}, criterion={criterion!r}); bank = EvaluationBank({task!r}, {distract})\n"
        "out = []\n"
        f"for i in {order}:\n"
        "    restore(env, bank.entry(i)); r = run_solver(env, SOLVERS.get(" + repr(task) + "), PandaPlanner(env.unwrapped))\n"
        "    q = env.unwrapped.agent.robot.get_qpos()[0].numpy().round(6).tolist()\n"
        "    out.append([r['success'], r['steps'], q])\n"
        "print('RESULT' + json.dumps(out))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    line = [x for x in proc.stdout.splitlines() if x.startswith("RESULT")][0]
    out = json.loads(line[6:])
    return out[::-1] if reverse else out


def determinism(task: str, distract: bool, m: int, criterion: str = "paper") -> dict:
    # The second process solves the entries in the opposite order, so a plan that leaned on
    # what ran before it in the process (an unseeded random stream) would show up here.
    # Counted: same outcome (success), and same trajectory (steps and final joint positions).
    a = one_process_outcomes(task, distract, m, criterion=criterion)
    b = one_process_outcomes(task, distract, m, reverse=True, criterion=criterion)
    same_outcome = sum(x[0] == y[0] for x, y in zip(a, b, strict=True))
    identical = sum(x == y for x, y in zip(a, b, strict=True))
    return dict(same_outcome=f"{same_outcome}/{len(a)}", identical_trajectory=f"{identical}/{len(a)}")


def report_row(cell: tuple[str, bool], args: dict) -> dict:
    """One (task, distract) row of the report."""
    from omegaconf import OmegaConf

    task, distract = cell
    row = dict(task=task, distract=distract, paper_steps=OmegaConf.load(REPO / f"conf/task/{task}.yaml").paper_oracle_steps)
    crit = args["criterion"]
    row |= fresh_seeds(task, distract, args["seeds"], crit) | build_admission(task, distract)
    row |= (bank_from_records(task, distract, args["bank"], args["results"], crit)
            or bank_replay(task, distract, args["bank"], criterion=crit))
    if args["spread"]:  # the entries beyond the protocol's 60, grown later, replayed by today's oracle
        spread = bank_replay(task, distract, args["spread"], start=PROTOCOL_ENTRIES, criterion=crit)
        row |= dict(spread_success=spread["bank_success"], spread_n=spread["bank_n"])
    if args["determinism"]:
        row |= determinism(task, distract, args["determinism"], crit)
    return row


def main() -> None:
    from roboreel.tasks import TASKS

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--bank", type=int, default=20)
    ap.add_argument("--determinism", type=int, default=0)
    ap.add_argument("--tasks", nargs="*", default=TASKS.names())
    ap.add_argument("--out", type=Path, default=REPO / "results/oracle")
    ap.add_argument("--results", type=Path, default=REPO / "results", help="where the ND / WD records are")
    ap.add_argument("--spread", type=int, default=0,
                    help="also replay this many entries spread over entries 60 .. the bank's last")
    ap.add_argument("--jobs", type=int, default=1, help="rows computed in parallel (one simulator each)")
    ap.add_argument("--criterion", choices=("paper", "strict"), default="paper",
                    help="the success criterion every figure is read by (strict: report-strict.{md,csv})")
    args = ap.parse_args()

    cells = [(task, distract) for task in args.tasks for distract in (False, True)]
    rows = []
    with ProcessPoolExecutor(args.jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        for row in pool.map(report_row, cells, [vars(args)] * len(cells)):
            rows.append(row)
            print(json.dumps(row), flush=True)
    frame = pd.DataFrame(rows)
    name = "report" if args.criterion == "paper" else f"report-{args.criterion}"
    old = args.out / f"{name}.csv"
    if old.exists():  # rows of tasks not recomputed this time are kept
        kept = pd.read_csv(old)
        frame = pd.concat([kept[~kept.task.isin(args.tasks)], frame], ignore_index=True)
    print(write_report(frame, args.out, name))


def write_report(frame: pd.DataFrame, out: Path, name: str = "report") -> str:
    """Judge every row against the targets, write `name`.{csv,md}, return the table as text."""
    frame = frame.drop(columns="meets_target", errors="ignore").sort_values(["task", "distract"])
    frame = frame.reset_index(drop=True)
    for col in ("fresh_n", "bank_n", "spread_n", "build_attempts"):
        if col in frame:
            frame[col] = frame[col].astype("Int64")
    # The targets: >= 90% on fresh seeds, 100% when replaying its own bank entries.
    frame["meets_target"] = (frame.fresh_success >= 90.0) & (frame.bank_success == 100.0)
    if "spread_success" in frame:
        frame["meets_target"] &= frame.spread_success.isna() | (frame.spread_success == 100.0)
    out.mkdir(parents=True, exist_ok=True)
    frame.to_csv(out / f"{name}.csv", index=False)
    text = frame.to_string(index=False, float_format=lambda v: f"{v:.1f}")
    title = "Oracle report" + ("" if name == "report" else f" ({name.removeprefix('report-')} criterion)")
    (out / f"{name}.md").write_text(f"# {title}\n\n```\n{text}\n```\n")
    return text


if __name__ == "__main__":
    main()
