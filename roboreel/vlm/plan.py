"""Pick-and-place plans written by a VLM from a human video (the SeeDo row).

SeeDo's planner watches the demonstration and writes the task as a sequence of steps in a
fixed vocabulary: ``pick X``, ``place_on Y``, ``place_in Y``, with X and Y among the scene's
object names (and ``table`` for Y). The answer is a JSON object ``{"plan": [{"action": ...,
"object": ...}, ...]}``; it is parsed here (syntax, vocabulary, names) and cached per demo in
``<demo>/plan.vlm.json``; whether the steps can be carried out in that order is the executor's
check (`baselines.seedo.plan`).

Decisions:

* Frames: `num_frames` uniformly over the whole video (as the instruction writer).
* The object names are part of the request (and so of the cache key): a plan cached for one
  scene's vocabulary is never read for another.
* A reply that is not JSON, has no steps, or names an action or object outside the vocabulary
  is rejected (nothing is cached), quoting the answer.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from dataclasses import dataclass, field

from roboreel.demos.frames import uniform_indices
from roboreel.vlm.client import (
    Frame,
    VLMAnswerError,
    VLMClient,
    VLMReply,
    VLMRequest,
    frame_loader,
    snippet,
    strip_reasoning,
)
from roboreel.vlm.demo import cache_file, video_name

ACTIONS = ("pick", "place_on", "place_in")
TABLE = "table"
PROMPT = (
    "These images are frames sampled in chronological order from a video of a person performing a "
    "tabletop manipulation task. The objects in the scene are: {objects}. Write the robot plan that "
    "repeats the task as a sequence of steps, each one of: pick <object>, place_on <object>, "
    "place_in <object> (use \"table\" to put an object down on the table). Use only these object "
    "names, exactly as written. Answer with JSON only, in the form "
    "{{\"plan\": [{{\"action\": \"pick\", \"object\": \"<name>\"}}, "
    "{{\"action\": \"place_on\", \"object\": \"<name>\"}}]}}."
)


@dataclass(frozen=True)
class Step:
    """One plan step: `action` (one of `ACTIONS`) applied to object `target`."""

    action: str
    target: str

    def __str__(self) -> str:
        return f"{self.action} {self.target}"


def _json_body(text: str):
    body = strip_reasoning(text).strip()
    fenced = re.search(r"```(?:json)?\s*(.*?)```", body, flags=re.S)
    if fenced:
        body = fenced.group(1).strip()
    try:
        return json.loads(body)
    except json.JSONDecodeError as e:
        raise VLMAnswerError(f"VLM plan is not JSON ({e.msg}); answer: {snippet(text)}") from None


def parse_plan(text: str, objects: Sequence[str]) -> tuple[Step, ...]:
    """The steps of a VLM plan answer, or VLMAnswerError naming what is wrong with it."""
    doc = _json_body(text)
    steps = doc.get("plan") if isinstance(doc, dict) else doc
    if not isinstance(steps, list) or not steps:
        raise VLMAnswerError(f"VLM plan has no steps (expected {{\"plan\": [...]}}); answer: {snippet(text)}")
    names = {*objects, TABLE}
    out = []
    for k, step in enumerate(steps):
        if not isinstance(step, dict) or not isinstance(step.get("action"), str) or not isinstance(step.get("object"), str):
            raise VLMAnswerError(f"VLM plan step {k} is not {{\"action\": ..., \"object\": ...}}; answer: {snippet(text)}")
        action, target = step["action"].strip().lower().replace(" ", "_"), step["object"].strip().lower()
        if action not in ACTIONS:
            raise VLMAnswerError(f"VLM plan step {k}: unknown action {action!r} (known: {', '.join(ACTIONS)}); "
                                 f"answer: {snippet(text)}")
        if target not in names:
            raise VLMAnswerError(f"VLM plan step {k}: unknown object {target!r} (the scene has: "
                                 f"{', '.join(sorted(names))}); answer: {snippet(text)}")
        out.append(Step(action, target))
    return tuple(out)


def parse_steps(lines: Sequence[str], objects: Sequence[str]) -> tuple[Step, ...]:
    """Steps written as ``"pick bowl"``, ``"place_on plate"`` (the expert plans in config)."""
    doc = {"plan": [dict(zip(("action", "object"), line.split(maxsplit=1), strict=False)) for line in lines]}
    return parse_plan(json.dumps(doc), objects)


@dataclass
class PlanWriter:
    """Writes one pick-and-place plan per demo through the VLM client (`vlm.plan` in conf).

    Args:
        client: the endpoint and its cache settings.
        camera: which camera's video is shown.
        num_frames: frames shown, uniformly over the video.
        cache_dir: where answers are cached; None means inside each demo folder.
    """

    client: VLMClient = field(default_factory=VLMClient)
    camera: str = "front"
    num_frames: int = 8
    cache_dir: str | None = None

    def request(self, demo, objects: Sequence[str]) -> VLMRequest:
        shown = [int(i) for i in uniform_indices(demo.num_frames, self.num_frames)]
        prompt = PROMPT.format(objects=", ".join([*objects, TABLE]))
        return VLMRequest(video_name(demo, self.camera), "plan", (*(Frame(i) for i in shown), prompt))

    def plan(self, demo, objects: Sequence[str]) -> VLMReply:
        """The plan for one demo in a scene of `objects` (`reply.value`: Steps), cached."""
        return self.client.ask(
            self.request(demo, objects), frame_loader(demo, self.camera),
            lambda text: parse_plan(text, objects), cache_file(demo, "plan", self.cache_dir),
            frame_size=demo.size)
