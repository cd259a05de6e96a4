"""Oracle report: success on fresh seeds, on its own bank entries, and process-to-process determinism.

Per task and distract setting: the oracle's success over N fresh seeds (a range disjoint
from banks, training data and demos), mean solve time and trajectory length next to the
paper's mean oracle lengths, and its success when replaying the first M bank entries.
Writes `results/oracle/report.{md,csv}` and prints the table.

    python scripts/oracle_report.py [--seeds 50] [--bank 20] [--tasks ...] [--determinism 10]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")
REPO = Path(__file__).resolve().parents[1]
REPORT_SEED_START = 4_000_000  # fresh seeds: outside the bank, training and demo ranges


def _solve(env, task):
    from roboreel.oracles import SOLVERS, PandaPlanner, run_solver

    t0 = time.perf_counter()
    res = run_solver(env, SOLVERS.get(task), PandaPlanner(env.unwrapped))
    return res["success"], res["steps"], time.perf_counter() - t0


def fresh_seeds(task: str, distract: bool, n: int) -> dict:
    from roboreel.banks.build import settle
    from roboreel.tasks import make_env

    env = make_env(task, distract=distract)
    outs = []
    for seed in range(REPORT_SEED_START, REPORT_SEED_START + n):
        env.reset(seed=seed, options=dict(reconfigure=True))
        settle(env)
        outs.append(_solve(env, task))
    env.close()
    ok = [o for o in outs if o[0]]
    return dict(fresh_success=100.0 * len(ok) / n, fresh_n=n,
                steps_mean=float(np.mean([o[1] for o in ok])) if ok else float("nan"),
                steps_std=float(np.std([o[1] for o in ok])) if ok else float("nan"),
                solve_s=float(np.mean([o[2] for o in outs])))


def bank_replay(task: str, distract: bool, m: int) -> dict:
    from roboreel.banks import BankError, EvaluationBank, restore
    from roboreel.tasks import make_env

    try:
        bank = EvaluationBank(task, distract)
    except BankError:
        return dict(bank_success=float("nan"), bank_n=0)
    env = make_env(task, distract=distract)
    m = min(m, len(bank))
    wins = 0
    for i in range(m):
        restore(env, bank.entry(i))
        wins += _solve(env, task)[0]
    env.close()
    return dict(bank_success=100.0 * wins / m, bank_n=m)


def one_process_outcomes(task: str, distract: bool, m: int) -> list:
    code = (
        "import json,sys\n"
        "from roboreel.banks import EvaluationBank, restore\n"
        "from roboreel.oracles import SOLVERS, PandaPlanner, run_solver\n"
        "from roboreel.tasks import make_env\n"
        f"env = make_env({task!r}, distract={distract}); bank = EvaluationBank({task!r}, {distract})\n"
        "out = []\n"
        f"for i in range(min({m}, len(bank))):\n"
        "    restore(env, bank.entry(i)); r = run_solver(env, SOLVERS.get(" + repr(task) + "), PandaPlanner(env.unwrapped))\n"
        "    q = env.unwrapped.agent.robot.get_qpos()[0].numpy().round(6).tolist()\n"
        "    out.append([r['success'], r['steps'], q])\n"
        "print('RESULT' + json.dumps(out))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    line = [x for x in proc.stdout.splitlines() if x.startswith("RESULT")][0]
    return json.loads(line[6:])


def determinism(task: str, distract: bool, m: int) -> dict:
    a, b = one_process_outcomes(task, distract, m), one_process_outcomes(task, distract, m)
    same = sum(x == y for x, y in zip(a, b, strict=True))
    return dict(determinism=f"{same}/{len(a)} identical")


def main() -> None:
    from roboreel.tasks import TASKS

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--bank", type=int, default=20)
    ap.add_argument("--determinism", type=int, default=0)
    ap.add_argument("--tasks", nargs="*", default=TASKS.names())
    ap.add_argument("--out", type=Path, default=REPO / "results/oracle")
    args = ap.parse_args()
    from omegaconf import OmegaConf

    rows = []
    for task in args.tasks:
        paper = OmegaConf.load(REPO / f"conf/task/{task}.yaml").paper_oracle_steps
        for distract in (False, True):
            row = dict(task=task, distract=distract, paper_steps=paper)
            row |= fresh_seeds(task, distract, args.seeds) | bank_replay(task, distract, args.bank)
            if args.determinism:
                row |= determinism(task, distract, args.determinism)
            rows.append(row)
            print(json.dumps(row), flush=True)
    frame = pd.DataFrame(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    frame.to_csv(args.out / "report.csv", index=False)
    text = frame.to_string(index=False, float_format=lambda v: f"{v:.1f}")
    (args.out / "report.md").write_text(f"# Oracle report\n\n```\n{text}\n```\n")
    print(text)


if __name__ == "__main__":
    main()
