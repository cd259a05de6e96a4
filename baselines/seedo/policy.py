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

from baselines.seedo.plan import PlanError, check_plan, quote
from baselines.seedo.primitives import Scene, ScriptedRun, execute
from roboreel.oracles.planner import ObservedPlanner
from roboreel.policies.base import EnvSpec, Episode, Policy
from roboreel.vlm.plan import parse_steps

PLANNERS = ("vlm", "expert")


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
        self.runs: dict[int, ScriptedRun] = {}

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
            run = self.runs[int(i)] = ScriptedRun(scene, self._planner_for(int(i)), done_note="plan_done",
                                                   failure_note="primitive_failure")
            run.info = {"planner": self.planner}
            try:
                steps = tuple(self.plan_for(episode))
                run.info["plan"] = quote(steps)
                check_plan(steps, self.objects)
                run.motion = execute(scene, run.planner, steps)
            except Exception as exc:  # noqa: BLE001  (this rollout's failure, recorded with the plan)
                run.error = exc
                run.info["plan_error"] = str(exc)

    def act(self, obs: dict, env_idx) -> list:
        return [self.runs[int(i)].chunk(obs, b) for b, i in enumerate(env_idx)]

    def episode_info(self, env_idx) -> list[dict]:
        return [dict(self.runs[int(i)].info) if int(i) in self.runs else {} for i in env_idx]

    def provenance(self) -> dict:
        if self.planner == "vlm":
            return {"vlm_model": self.plans.client.model}
        return {"planner": "expert"}
