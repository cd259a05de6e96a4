"""One VLM client for every VLM step (keyframes, instructions, plans).

* `VLMClient`: any OpenAI-compatible endpoint through the `openai` package, answers cached on
  disk per video, retries with back-off, a clear error when no endpoint is configured.
* `KeyframeAnnotator` (the keyframe pi0.5 variant), `InstructionWriter` (VLM + pi0.5),
  `PlanWriter` (SeeDo's pick-and-place plans).
* `FakeEndpoint`: a scripted endpoint on 127.0.0.1 for tests and dry runs.

Command line: ``python -m roboreel.vlm annotate|instruct|plan suite=<suite> task=<task>`` fills the
cache ahead of a sweep, which then runs without the endpoint.
"""

from roboreel.vlm.client import (
    Frame,
    VLMAnswerError,
    VLMClient,
    VLMEndpointError,
    VLMError,
    VLMNotConfiguredError,
    VLMReply,
    VLMRequest,
)
from roboreel.vlm.demo import cache_file, sampled_frames, video_name
from roboreel.vlm.fake import FakeEndpoint, Reply
from roboreel.vlm.instruct import InstructionWriter, parse_instruction
from roboreel.vlm.keyframes import KeyframeAnnotator, parse_keyframe_answer, save_keyframes
from roboreel.vlm.plan import PlanWriter, Step, parse_plan

__all__ = [
    "FakeEndpoint",
    "Frame",
    "InstructionWriter",
    "KeyframeAnnotator",
    "PlanWriter",
    "Reply",
    "Step",
    "VLMAnswerError",
    "VLMClient",
    "VLMEndpointError",
    "VLMError",
    "VLMNotConfiguredError",
    "VLMReply",
    "VLMRequest",
    "cache_file",
    "parse_instruction",
    "parse_keyframe_answer",
    "parse_plan",
    "sampled_frames",
    "save_keyframes",
    "video_name",
]
