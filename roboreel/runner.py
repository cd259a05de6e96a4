"""One Hydra job = one evaluation run of one cell: set up, roll out, record.

`run(cfg)` builds the run's session from the composed config, lets the configured
executor simulate the rollouts not yet recorded, and returns the run's success rate.
Aggregation happens elsewhere (`roboreel.results`); a job's identity (suite label, config
hash, results root) lives in `roboreel.protocol.identity`. In a sweep that keeps going
(`sweep.keep_going`), a job that fails leaves its error beside its run file
(`roboreel.protocol.failures`) for the end-of-sweep table and report, instead of
stopping the sweep.
"""

from __future__ import annotations

import logging

from omegaconf import DictConfig

from roboreel.protocol import failures
from roboreel.protocol.identity import record_path, results_root, run_label
from roboreel.protocol.records import write_policy_meta
from roboreel.protocol.session import PolicyCannotAttempt, RunSession

log = logging.getLogger("roboreel")


def run(cfg: DictConfig) -> float:
    """Run one evaluation run; returns its success rate in percent (NaN for an N/A or failed cell)."""
    try:
        return _run(cfg)
    except Exception as exc:
        if not failures.keep_going(cfg):
            raise
        return _failed(cfg, exc)


def _run(cfg: DictConfig) -> float:
    try:
        session = RunSession(cfg)
    except PolicyCannotAttempt as exc:  # an N/A cell: nothing to run, the table says N/A
        log.warning("skipped: %s", exc)
        return float("nan")
    try:
        rate = session.execute()
    finally:
        session.close()
    failures.clear_failure(_run_file(cfg))
    return rate


def _failed(cfg: DictConfig, exc: Exception) -> float:
    """Keep the job's error for the table and the sweep's report; the sweep goes on."""
    label = run_label(cfg)
    write_policy_meta(results_root(cfg) / label, cfg)  # the row exists in the table, its cell says why it is empty
    failure = failures.record_failure(_run_file(cfg), cfg, label, exc)
    log.error("job failed (the sweep goes on; its table footnotes this cell): %s %s %s run %d: %s",
              label, failure.policy, failure.task, failure.run, failure.error, exc_info=exc)
    return float("nan")


def _run_file(cfg: DictConfig):
    return record_path(results_root(cfg), run_label(cfg), cfg.policy.name, cfg.task.id, int(cfg.eval.run))
