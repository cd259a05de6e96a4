"""The oracle interface: a per-task solver that plans from the live simulator state.

A solver is a generator function `solve(env, planner) -> Iterator[np.ndarray]` that
yields chunks of 8-d pd_joint_pos actions. The caller executes each chunk and only then
resumes the generator, so every phase is planned from the state the previous phase left
behind (never from stored actions). Solvers raise `OracleFailure` when a phase has no
plan; a trajectory only counts when the env's own `evaluate()` says success.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np

from roboreel.registry import Registry

Solver = Callable[..., Iterator[np.ndarray]]
SOLVERS: Registry[Solver] = Registry(
    "oracle solver", hint="Add one with @SOLVERS.register('<task>') in roboreel/oracles/<task>.py."
)


def solver_revision(task: str) -> int:
    """The revision of `task`'s solver (its `revision` attribute, 1 when unset).

    A solver whose motions change gets the next revision, so what was made with the old
    motions is known by it: stand-in demos are redone (`roboreel.demos.synth`) and the
    oracle's records name it (`OraclePolicy.provenance`).
    """
    return int(getattr(SOLVERS.get(task), "revision", 1))


class OracleFailure(RuntimeError):
    """The oracle found no plan for a phase (the start state is then not admitted to a bank)."""


def run_solver(env, solver: Solver, planner, stop_on_success: bool = True, settle_steps: int = 15) -> dict:
    """Execute a solver on a (wrapped) env until it ends; returns success, steps and the reason.

    When the solver's phases are spent without success yet, the robot holds its pose for up
    to `settle_steps` more steps (a released object may still be coming to rest), as the
    oracle policy does during evaluation. Used by the bank builder and the oracle report;
    the evaluation runner drives the oracle through the policy interface instead
    (`roboreel.policies.oracle`).
    """
    steps, info, reason = 0, {}, None
    gen = solver(env.unwrapped, planner)
    try:
        for chunk in gen:
            for action in chunk:
                _, _, terminated, truncated, info = env.step(action)
                steps += 1
                if (terminated and stop_on_success) or truncated:
                    gen.close()
                    return dict(success=bool(info["success"]), steps=steps, reason=None if info["success"] else "horizon")
        hold = np.hstack([planner.qpos()[:7], chunk[-1, 7]]).astype(np.float32) if steps else None
        for _ in range(settle_steps if hold is not None and not info["success"] else 0):
            _, _, terminated, truncated, info = env.step(hold)
            steps += 1
            if terminated or truncated:
                break
    except OracleFailure as exc:
        reason = str(exc)
    info = info or env.unwrapped.evaluate()
    return dict(success=bool(info["success"]), steps=steps, reason=reason)
