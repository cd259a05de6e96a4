"""What a pi0.5 policy is shown, the same for both back ends (in-process torch, served openpi).

* Demo frames: `num_frames` front-view frames of the shown video, chosen uniformly or around
  its keyframes (`roboreel.demos.frames`, weights 1 / (d + eps)), with their absolute frame
  numbers (the temporal position embedding reads those), at `size`.
* The prompt: fixed ("complete the task", the video-conditioned rows), the task's written
  description (the expert-language row), or the VLM's instruction for the shown video (the
  VLM + pi0.5 row, from the `roboreel.vlm` cache).
* The state: slices of the 36-d proprio (`roboreel.tasks.proprio.PROPRIO_LAYOUT`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from roboreel.demos.frames import keyframe_indices, uniform_indices
from roboreel.tasks.proprio import PROPRIO_LAYOUT

SELECTIONS = ("uniform", "keyframes")
PROMPT_SOURCES = ("fixed", "description", "instruction")


@dataclass
class DemoFrames:
    """The demo frames a video-conditioned pi0.5 sees.

    Args:
        num_frames: frames taken from the video (the paper: 32).
        selection: "uniform" or "keyframes" (around the demo's keyframes.json).
        camera: the demo camera (the paper: front).
        size: (h, w) of the frames.
        eps: the keyframe weights' epsilon.
    """

    num_frames: int = 32
    selection: str = "uniform"
    camera: str = "front"
    size: Sequence[int] = (224, 224)
    eps: float = 1.0

    def __post_init__(self):
        if self.selection not in SELECTIONS:
            raise ValueError(f"unknown demo frame selection {self.selection!r}; known: {', '.join(SELECTIONS)}")

    def indices(self, demo, seed: int) -> np.ndarray:
        if self.selection == "uniform":
            return uniform_indices(demo.num_frames, self.num_frames)
        keyframes = demo.keyframes
        if not keyframes:
            raise ValueError(f"{demo.path} has no keyframes.json for keyframe sampling; annotate it with "
                             "python -m roboreel.vlm annotate ... save=true (stand-ins ship ground truth)")
        return keyframe_indices(demo.num_frames, self.num_frames, keyframes, self.eps, seed)

    def __call__(self, demo, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """(frames (N, h, w, 3) uint8, frame numbers (N,) int64) of one demo."""
        idx = self.indices(demo, seed)
        return demo.frames(self.camera, idx.tolist(), size=tuple(self.size)), idx.astype(np.int64)


def state_vector(proprio: np.ndarray, parts: Sequence[str]) -> np.ndarray:
    """The named slices of (B, 36) proprio side by side, float32."""
    unknown = [p for p in parts if p not in PROPRIO_LAYOUT]
    if unknown:
        raise ValueError(f"unknown state parts {unknown}; known: {', '.join(PROPRIO_LAYOUT)}")
    proprio = np.asarray(proprio, dtype=np.float32)
    return np.concatenate([proprio[..., PROPRIO_LAYOUT[p]] for p in parts], axis=-1)


def watches(model) -> bool:
    """Whether a pi0.5 row built from `model` (its config's `model` node) watches the demo: it is
    shown demo frames, or the VLM writes its instruction from the video. The torch back end drops
    the frames of a checkpoint trained without video, so this may render demos it then does not
    read, never the other way round."""
    prompt = model.get("prompt") or {}
    return model.get("demo") is not None or prompt.get("source", "fixed") == "instruction"


@dataclass
class Prompt:
    """Where the language prompt comes from.

    Args:
        source: "fixed" (`text`), "description" (the task's), or "instruction" (the VLM's).
        text: the fixed prompt.
        instructions: a `roboreel.vlm.InstructionWriter` (for "instruction").
    """

    source: str = "fixed"
    text: str = "complete the task"
    instructions: object = None

    def __post_init__(self):
        if self.source not in PROMPT_SOURCES:
            raise ValueError(f"unknown prompt source {self.source!r}; known: {', '.join(PROMPT_SOURCES)}")
        if self.source == "instruction" and self.instructions is None:
            raise ValueError("prompt source 'instruction' needs policy.prompt.instructions (${vlm.instruct})")

    def __call__(self, episode) -> str:
        if self.source == "fixed":
            return self.text
        if self.source == "description":
            return episode.description
        if episode.demo is None:
            raise ValueError("the VLM instruction needs a demo, and this rollout shows none")
        return self.instructions.instruct(episode.demo).value
