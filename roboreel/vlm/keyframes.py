"""Keyframe annotation by a VLM, as in the paper's BPP-inspired pi0.5 variant.

The video is downsampled to 2 fps, the frames are sent with their indices and the paper's
prompt (appendix, "Example Prompt for Annotating Keyframes with BPP"; the paper used
GPT-5.4-mini), and the JSON answer ``{"keyframes": [...]}`` is validated. Answers are cached
in ``<demo>/keyframes.vlm.json`` by the client; `save_keyframes` writes them as the demo's
``keyframes.json`` (source ``vlm:<model>``), which `roboreel.demos.frames` samples around.

Decisions:

* Frames shown: `sampled_frames` at 2 fps, first and last frame included.
* Answer: a JSON object with a list under "keyframes" (the prompt's schema), or a bare list;
  a ```json fence and a leading ``<think>`` block are tolerated. Every entry must be an
  integer in ``[0, T - 1]`` and, unless ``allow_unshown``, one of the indices shown (the
  prompt asks for indices "from those shown"). Repeats are dropped, the list sorted; an empty
  list is rejected.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field

from roboreel.demos.layout import KEYFRAMES, format_ids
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
from roboreel.vlm.demo import cache_file, sampled_frames, video_name

SYSTEM_PROMPT = (
    "You are a robot manipulation analysis assistant. Identify keyframes \u2014 frames that "
    "capture a distinct, task-relevant state transition: gripper opens or closes, contact "
    "with an object is established or released, an object starts or stops moving, or a "
    'sub-goal is reached. Return ONLY a JSON object with a single key "keyframes" whose '
    "value is a list of integer frame indices from those shown. Do not include any other "
    "text.\n"
    'Example: {"keyframes": [0, 42, 111]}'
)
USER_PROMPT = (
    "Task: {task}. Below are {count} frames sampled from the episode. Each frame is labeled "
    "with its index in the original video.\n{indices}"
)
FINAL_PROMPT = "Identify the keyframes for this task. Return the JSON object only."
FRAME_LABEL = "Frame {index}:"


def strip_fence(text: str) -> str:
    """The JSON part of an answer: drop a <think> block and a ``` / ```json fence."""
    text = strip_reasoning(text)
    m = re.search(r"```(?:json)?\s*(.*?)```", text, flags=re.S | re.I)
    return m.group(1).strip() if m else text


def parse_keyframe_answer(text: str, num_frames: int, shown: list[int] | None = None) -> list[int]:
    """Validate a VLM answer and return its keyframes, sorted and unique.

    Args:
        text: the answer's content.
        num_frames: frames in the video; every keyframe must be in [0, num_frames - 1].
        shown: indices sent to the VLM; when given, every keyframe must be one of them.

    Raises:
        VLMAnswerError: not JSON, wrong schema, or offending indices (named).
    """
    expected = 'expected {"keyframes": [int, ...]}'
    try:
        doc = json.loads(strip_fence(text))
    except json.JSONDecodeError as e:
        raise VLMAnswerError(
            f"VLM answer is not JSON ({e.msg}); {expected}; answer: {snippet(text)}"
        ) from None
    frames = doc.get("keyframes") if isinstance(doc, dict) else doc
    if not isinstance(frames, list) or not frames:
        raise VLMAnswerError(
            f"VLM answer has no non-empty keyframe list; {expected}; answer: {snippet(text)}"
        )
    not_int = [x for x in frames if not isinstance(x, int) or isinstance(x, bool)]
    if not_int:
        raise VLMAnswerError(
            f"VLM keyframes must be integers, got {not_int[:10]}; answer: {snippet(text)}"
        )
    outside = sorted({x for x in frames if not 0 <= x < num_frames})
    if outside:
        raise VLMAnswerError(
            f"VLM keyframes {outside} outside the video's frames [0, {num_frames - 1}]; "
            f"answer: {snippet(text)}"
        )
    unshown = sorted(set(frames) - set(shown)) if shown is not None else []
    if unshown:
        raise VLMAnswerError(
            f"VLM keyframes {unshown} are not among the frames shown ({format_ids(shown)} "
            f"of [0, {num_frames - 1}]); set vlm.keyframes.allow_unshown=true to accept them; "
            f"answer: {snippet(text)}"
        )
    return sorted(set(frames))


def keyframe_request(video: str, task: str, shown: list[int]) -> VLMRequest:
    """The paper's order: task text, instruction, then each frame after its label."""
    user: list = [USER_PROMPT.format(task=task, count=len(shown), indices=shown), FINAL_PROMPT]
    for index in shown:
        user += [FRAME_LABEL.format(index=index), Frame(index)]
    return VLMRequest(video, "keyframes", tuple(user), SYSTEM_PROMPT)


@dataclass
class KeyframeAnnotator:
    """Annotates demo videos with keyframes through the VLM client (`vlm.keyframes` in conf).

    Args:
        client: the endpoint and its cache settings.
        camera: which camera's video is annotated (the paper's models watch "front").
        sample_fps: frames per second shown.
        max_frames: cap on frames shown, or None.
        allow_unshown: accept in-range keyframes that were not among the frames shown.
        cache_dir: where answers are cached; None means inside each demo folder.
    """

    client: VLMClient = field(default_factory=VLMClient)
    camera: str = "front"
    sample_fps: float = 2.0
    max_frames: int | None = None
    allow_unshown: bool = False
    cache_dir: str | None = None

    def request(self, demo, task_description: str) -> VLMRequest:
        shown = sampled_frames(demo.num_frames, demo.fps, self.sample_fps, self.max_frames)
        return keyframe_request(video_name(demo, self.camera), task_description,
                                [int(i) for i in shown])

    def annotate(self, demo, task_description: str) -> VLMReply:
        """Keyframes of one demo (`reply.value`), from the cache if asked before.

        Raises:
            VLMNotConfiguredError, VLMEndpointError, VLMAnswerError: see `VLMClient.ask`.
        """
        request = self.request(demo, task_description)
        shown = None if self.allow_unshown else request.frame_ids
        return self.client.ask(
            request, frame_loader(demo, self.camera),
            lambda text: parse_keyframe_answer(text, demo.num_frames, shown),
            cache_file(demo, "keyframes", self.cache_dir), frame_size=demo.size)


def save_keyframes(demo, reply: VLMReply, force: bool = False):
    """Write an annotation as the demo's keyframes.json (source "vlm:<model>").

    Raises:
        FileExistsError: keyframes.json holds ground truth and `force` is False.
    """
    path = demo.path / KEYFRAMES
    if path.is_file() and not force:
        source = json.loads(path.read_text()).get("source", "")
        if source == "ground_truth":
            raise FileExistsError(f"{path} holds ground-truth keyframes; pass force to replace")
    doc = {"keyframes": reply.value, "source": f"vlm:{reply.model}", "events": []}
    tmp = path.with_name(f".{KEYFRAMES}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(doc, indent=1))
    tmp.replace(path)
    return path
