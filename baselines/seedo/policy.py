"""SeeDo as a batched policy: a plan per episode, executed by the primitives, per sub-env.

At `reset` each sub-env gets its plan: from the VLM for the shown video (`planner: vlm`,
through `roboreel.vlm.PlanWriter`, cached per demo) or the plan written from the task's
description (`planner: expert`, the offline reference row). The plan is checked against the
scene (`plan.check_plan`); a plan that cannot be had or carried out makes that sub-env's
first chunk the error, which the rollout records as its `policy_error` with the plan quoted
in `policy_info`, and the other sub-envs go on; a VLM that is not configured or cannot be
reached stops the job instead (`NotAttempted`: no plan was had, nothing was attempted). When the plan is spent (or a primitive
fails) the arm holds its pose until the episode ends: a failed rollout, not an error.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from baselines.seedo.plan import PlanError, check_plan, quote
from baselines.seedo.primitives import Scene, execute
from roboreel.oracles.base import OracleFailure
from roboreel.oracles.planner import ObservedPlanner
from roboreel.policies.base import EnvSpec, Episode, Policy
from roboreel.vlm.plan import parse_steps

PLANNERS = ("vlm", "expert")


@dataclass
class _Run:
    """One sub-env's episode: its scene view, planner, plan and what the records say."""

    scene: Scene
    planner: ObservedPlanner
    steps: tuple = ()
    gen: object = None
    error: BaseException | None = None
    gripper: float = 1.0
    info: dict = field(default_factory=dict)


class SeeDoPolicy(Policy):
    """Plans from the demo (or the expert's plan), executed with ground-truth object poses.

    Args:
        planner: "vlm" (the paper's row) or "expert" (a reference row: `expert_plans`).
        plans: a `roboreel.vlm.PlanWriter` (`${vlm.plan}`), for planner "vlm".
        expert_plans: task -> steps such as ``["pick bowl", "place_on plate"]``.
        name: the preset's name; the expert planner must run under its own preset so its
            records are never labelled as the VLM row.
    """

    observations = ("proprio", "object_poses")
    uses_demo = True

    def __init__(self, planner: str = "vlm", plans=None, expert_plans: Mapping | None = None,
                 name: str = "seedo"):
        if planner not in PLANNERS:
            raise ValueError(f"unknown SeeDo planner {planner!r}; known: {', '.join(PLANNERS)}")
        if planner == "expert" and "expert" not in name:
            raise ValueError("policy.planner=expert is the reference row: run it as policy=seedo_expert, "
                             "so its records are not labelled as the VLM row (policy=seedo)")
        if planner == "vlm" and plans is None:
            raise ValueError("SeeDo's VLM planner needs policy.model.plans (${vlm.plan})")
        self.planner, self.plans, self.name = planner, plans, name
        self.expert_plans = {k: list(v) for k, v in (expert_plans or {}).items()}
        self.uses_demo = planner == "vlm"
        self.runs: dict[int, _Run] = {}

    @classmethod
    def watches(cls, model) -> bool:
        """The VLM planner watches the video; the expert plan is written from the task (no demo rendered)."""
        return model.get("planner", "vlm") == "vlm"

    def setup(self, spec: EnvSpec) -> None:
        super().setup(spec)
        if not spec.objects:
            raise ValueError("SeeDo needs the scene's objects (EnvSpec.objects); this executor gave none")
        self.objects = dict(spec.objects)
        self._planners = {}

    def _planner_for(self, i: int) -> ObservedPlanner:
        if i not in self._planners:  # built once per sub-env: mplib loads the URDF
            self._planners[i] = ObservedPlanner(self.spec.robot_uids, self.spec.control_freq)
        return self._planners[i]

    def plan_for(self, episode: Episode) -> tuple:
        """The episode's checked plan, or PlanError / a VLM error."""
        if self.planner == "expert":
            if episode.task not in self.expert_plans:
                raise PlanError(f"no expert plan for task {episode.task!r} (policy.expert_plans has "
                                f"{', '.join(sorted(self.expert_plans))})")
            return parse_steps(self.expert_plans[episode.task], list(self.objects))
        if episode.demo is None:
            raise PlanError("the VLM planner needs a demo, and this rollout shows none")
        return self.plans.plan(episode.demo, list(self.objects)).value

    def reset(self, episodes: Sequence[Episode], env_idx) -> None:
        for episode, i in zip(episodes, env_idx, strict=True):
            scene = Scene(self.objects)
            run = self.runs[int(i)] = _Run(scene, self._planner_for(int(i)))
            run.info = {"planner": self.planner}
            try:
                run.steps = tuple(self.plan_for(episode))
                run.info["plan"] = quote(run.steps)
                check_plan(run.steps, self.objects)
                run.gen = execute(scene, run.planner, run.steps)
            except Exception as exc:  # noqa: BLE001  (this rollout's failure, recorded with the plan)
                run.error = exc
                run.info["plan_error"] = str(exc)

    def act(self, obs: dict, env_idx) -> list:
        out = []
        for b, i in enumerate(env_idx):
            run = self.runs[int(i)]
            if run.error is not None:
                out.append(run.error)
                continue
            run.scene.update({"proprio": obs["proprio"][b],
                              "object_poses": {k: v[b] for k, v in obs["object_poses"].items()}})
            run.planner.observe(run.scene.qpos)
            out.append(self._next(run))
        return out

    def _next(self, run: _Run) -> np.ndarray:
        if run.gen is not None:
            try:
                chunk = next(run.gen)
                run.gripper = float(chunk[-1, 7])
                return chunk
            except StopIteration:
                run.gen, run.info["plan_done"] = None, True
            except OracleFailure as exc:
                run.gen, run.info["primitive_failure"] = None, str(exc)
        return np.hstack([run.scene.qpos[:7], run.gripper]).astype(np.float32)[None]

    def episode_info(self, env_idx) -> list[dict]:
        return [dict(self.runs[int(i)].info) if int(i) in self.runs else {} for i in env_idx]

    def provenance(self) -> dict:
        if self.planner == "vlm":
            return {"vlm_model": self.plans.client.model}
        return {"planner": "expert"}
