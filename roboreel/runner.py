"""One Hydra job = one evaluation run of one cell: set up, roll out, record.

`run(cfg)` builds the run's session from the composed config, lets the configured
executor simulate the rollouts not yet recorded, and returns the run's success rate.
Aggregation happens elsewhere (`roboreel.results`); a job's identity (suite label, config
hash, results root) lives in `roboreel.protocol.identity`.
"""

from __future__ import annotations

import logging

from omegaconf import DictConfig

from roboreel.protocol.session import PolicyCannotAttempt, RunSession

log = logging.getLogger("roboreel")


def run(cfg: DictConfig) -> float:
    """Run one evaluation run; returns its success rate in percent (NaN for an N/A cell)."""
    try:
        session = RunSession(cfg)
    except PolicyCannotAttempt as exc:  # an N/A cell: nothing to run, the table says N/A
        log.warning("skipped: %s", exc)
        return float("nan")
    try:
        return session.execute()
    finally:
        session.close()
