"""A SeeDo plan checked against the scene before the robot moves.

The VLM's answer is already in the vocabulary (`roboreel.vlm.plan`); here the steps must also
make sense in order: a pick only with an empty hand, a place only while holding, never an
object onto itself or a place into something that holds nothing, and the hand empty at the
end. A plan that fails is a `PlanError` quoting the plan, which the rollout records as a
`policy_error` (the run goes on).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from roboreel.vlm.plan import TABLE, Step

CONTAINER_KEYS = ("floor_height", "nest_height")  # geometry that says an object can hold another


class PlanError(ValueError):
    """The plan cannot be carried out in this scene (the message quotes it)."""


def quote(steps: Sequence[Step]) -> str:
    return "; ".join(str(s) for s in steps) or "(empty)"


def check_plan(steps: Sequence[Step], objects: Mapping) -> None:
    """Raise PlanError if `steps` cannot be executed in order in a scene of `objects` (key -> AssetSpec)."""
    if not steps:
        raise PlanError("the plan is empty")
    held = None
    for k, step in enumerate(steps):
        if step.target != TABLE and step.target not in objects:
            raise PlanError(f"step {k} ({step}): no object {step.target!r} in this scene "
                            f"(it has {', '.join(sorted(objects))}); plan: {quote(steps)}")
        if step.action == "pick":
            if step.target == TABLE:
                raise PlanError(f"step {k} ({step}): the table cannot be picked; plan: {quote(steps)}")
            if held is not None:
                raise PlanError(f"step {k} ({step}): the hand still holds {held}; plan: {quote(steps)}")
            held = step.target
            continue
        if held is None:
            raise PlanError(f"step {k} ({step}): nothing is held to place; plan: {quote(steps)}")
        if step.target == held:
            raise PlanError(f"step {k} ({step}): {held} cannot be placed on itself; plan: {quote(steps)}")
        if step.action == "place_in" and (step.target == TABLE or not _container(objects[step.target])):
            raise PlanError(f"step {k} ({step}): {step.target} cannot hold anything; plan: {quote(steps)}")
        held = None
    if held is not None:
        raise PlanError(f"the plan ends holding {held}; plan: {quote(steps)}")


def _container(spec) -> bool:
    return any(key in spec.extra for key in CONTAINER_KEYS)
