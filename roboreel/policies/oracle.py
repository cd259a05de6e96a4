"""The oracle as a policy: the task's scripted solver, planning from the replayed state.

Each `act` call that finds the current chunk spent resumes the solver, which plans its
next phase from the live simulator state. When the solver ends (or finds no plan) the
policy holds its pose until the episode ends, so an oracle failure is an ordinary failed
rollout (a timeout), not an error.
"""

from __future__ import annotations

import numpy as np

from roboreel.oracles import SOLVERS, OracleFailure, PandaPlanner, solver_revision
from roboreel.policies.base import Episode, SimplePolicy


class OraclePolicy(SimplePolicy):
    """Scripted mplib solver of the episode's task (privileged: reads the simulator)."""

    privileged = True
    observations = ()  # it reads the simulator itself

    def __init__(self, action_noise: float = 0.0):
        # Gaussian noise (rad) on the arm's joint targets, seeded by the episode: the check
        # that the strict criterion is not over-strict (a slightly shaky solver still meets it).
        self.action_noise = float(action_noise)
        self._planner_for = None
        self._planner = None
        self.failure: str | None = None

    def reset(self, episode: Episode) -> None:
        env = episode.env
        if self._planner_for is not env:  # the planner depends only on the robot, not the scene
            self._planner, self._planner_for = PandaPlanner(env), env
        self._env = env
        self._gen = SOLVERS.get(episode.task)(env, self._planner)
        self._gripper, self.failure = 1.0, None
        self._rng = np.random.default_rng(episode.seed)

    def act(self, obs: dict) -> np.ndarray:
        if self._gen is not None:
            try:
                chunk = next(self._gen)
                self._gripper = float(chunk[-1, 7])
                return self._noisy(chunk)
            except StopIteration:
                self._gen = None
            except OracleFailure as exc:
                self._gen, self.failure = None, str(exc)
        qpos = self._env.agent.robot.get_qpos()[0, :7].cpu().numpy()
        return self._noisy(np.hstack([qpos, self._gripper]).astype(np.float32)[None])

    def _noisy(self, chunk: np.ndarray) -> np.ndarray:
        if not self.action_noise:
            return chunk
        out = np.array(chunk, dtype=np.float32, copy=True)
        out[:, :7] += self._rng.normal(0.0, self.action_noise, size=out[:, :7].shape).astype(np.float32)
        return out

    def info(self) -> dict:
        return {"oracle_failure": self.failure} if self.failure else {}

    def provenance(self) -> dict:
        # Task-agnostic (it is asked before any episode): the solvers past their first revision.
        revisions = {task: solver_revision(task) for task in sorted(SOLVERS.names())}
        return {"solver_revisions": ",".join(f"{t}={r}" for t, r in revisions.items() if r != 1)}
