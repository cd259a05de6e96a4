"""Instructions written by a VLM from a human video (the VLM + pi0.5 row).

The paper's prompt (appendix, "Example Prompt for Using VLM to Annotate Human Videos"; the
paper used Qwen3-VL-4B): the frames in chronological order, then the request to write an
instruction a different operator could follow without the video. Cached per demo in
``<demo>/instruction.vlm.json``; a language-conditioned pi0.5 trains and acts on the answer.

Decisions:

* Frames: `num_frames` uniformly spread over the whole video, both ends included (the paper
  does not say how many; 8 keeps a 4B model's context small and shows every phase).
* Answer: the text with a ``<think>`` block, surrounding quotes and an ``Instruction:``
  label removed, whitespace collapsed. An empty answer, a refusal ("I'm sorry", "I cannot",
  ...) or one longer than `max_chars` is rejected (nothing is cached), since the policy would
  silently act on it.
"""

from __future__ import annotations

import re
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

PROMPT = (
    "These images are frames sampled in chronological order from a video of a person "
    "performing a manipulation task. Write the complete and clean task instruction for this "
    "video so a different human operator can reproduce the task without looking at the video."
)
REFUSALS = re.compile(r"^(i'?m sorry|i am sorry|sorry|i can(no|')t|i am unable|i'?m unable|as an ai)",
                      re.I)


def parse_instruction(text: str, max_chars: int = 400) -> str:
    """The instruction in a VLM answer, or VLMAnswerError naming what is wrong with it."""
    out = strip_reasoning(text)
    out = re.sub(r"^\s*\**\s*(task\s+)?instruction\s*\**\s*:\s*", "", out, flags=re.I)
    out = " ".join(out.split()).strip().strip("\"'\u201c\u201d").strip()
    if not out:
        raise VLMAnswerError(f"VLM instruction is empty; answer: {snippet(text)}")
    if REFUSALS.match(out):
        raise VLMAnswerError(f"VLM refused to write an instruction; answer: {snippet(text)}")
    if len(out) > max_chars:
        raise VLMAnswerError(
            f"VLM instruction is {len(out)} characters (limit vlm.instruct.max_chars="
            f"{max_chars}): not one instruction; answer: {snippet(text)}")
    return out


@dataclass
class InstructionWriter:
    """Writes one instruction per demo through the VLM client (`vlm.instruct` in conf).

    Args:
        client: the endpoint and its cache settings.
        camera: which camera's video is shown.
        num_frames: frames shown, uniformly over the video.
        max_chars: longest instruction accepted.
        cache_dir: where answers are cached; None means inside each demo folder.
    """

    client: VLMClient = field(default_factory=VLMClient)
    camera: str = "front"
    num_frames: int = 8
    max_chars: int = 400
    cache_dir: str | None = None

    def request(self, demo) -> VLMRequest:
        shown = [int(i) for i in uniform_indices(demo.num_frames, self.num_frames)]
        user = (*(Frame(i) for i in shown), PROMPT)
        return VLMRequest(video_name(demo, self.camera), "instruction", user)

    def instruct(self, demo) -> VLMReply:
        """The instruction for one demo (`reply.value`), from the cache if asked before."""
        return self.client.ask(
            self.request(demo), frame_loader(demo, self.camera),
            lambda text: parse_instruction(text, self.max_chars),
            cache_file(demo, "instruction", self.cache_dir), frame_size=demo.size)
