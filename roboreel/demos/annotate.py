"""Keyframe annotation by a VLM, as in the paper's BPP-inspired pi0.5 variant.

The video is downsampled to 2 fps, the frames are sent with their indices to any
OpenAI-compatible chat-completions endpoint (the paper used GPT-5.4-mini) with the
paper's prompt, and the JSON answer ``{"keyframes": [...]}`` is validated and cached
per video, keyed by model and prompt hash, so a second call sends no request and a
cached video needs no endpoint at all.

Only the standard library talks HTTP (urllib), so this adds no dependency.

Decisions:

* Frames shown: ``floor((T - 1) / fps * 2) + 1`` frames spread evenly over the whole
  video with `uniform_indices` (about 2 fps, first and last frame included, since the
  end state is where the task's sub-goal is reached).
* Images: JPEG, longest side at most `max_side` (640 by default; the paper does not say).
* Answer: a JSON object with a list under "keyframes" (the prompt's schema), or a bare
  list; a ```json fence and a leading ``<think>`` block are tolerated. Every entry must
  be an integer in ``[0, T - 1]`` and, unless ``allow_unshown``, one of the indices shown
  (the prompt asks for indices "from those shown"). Repeats are dropped, the list sorted;
  an empty list is rejected.
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import re
import time
import urllib.error
import urllib.request
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from roboreel.demos.dataset import Demo
from roboreel.demos.frames import uniform_indices
from roboreel.demos.layout import KEYFRAMES, KEYFRAMES_VLM, format_ids

# The paper's prompt (appendix, "Example Prompt for Annotating Keyframes with BPP").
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
MAX_RESPONSE_BYTES = 8 << 20


class AnnotatorError(RuntimeError):
    """Keyframe annotation failed; the message says why."""


class VLMNotConfiguredError(AnnotatorError):
    """No endpoint is configured and the answer is not cached."""


class VLMEndpointError(AnnotatorError):
    """The endpoint could not be reached or answered with an HTTP error."""

    retryable = False  # set per instance: connection errors, 429 and 5xx are worth a retry


class KeyframeAnnotationError(AnnotatorError):
    """The VLM's answer is not valid keyframe JSON, or names frames it may not."""


def snippet(text: str, limit: int = 300) -> str:
    """The start of a text for error messages."""
    text = str(text)
    return repr(text[:limit] + ("..." if len(text) > limit else ""))


def vlm_frame_indices(
    num_frames: int, fps: float, sample_fps: float = 2.0, max_frames: int | None = None
) -> np.ndarray:
    """Indices of the frames shown to the VLM: about `sample_fps`, both ends included."""
    count = int(np.floor((num_frames - 1) / fps * sample_fps + 1e-9)) + 1
    if max_frames is not None:
        count = min(count, max_frames)
    return np.unique(uniform_indices(num_frames, max(count, 1)))


def strip_fence(text: str) -> str:
    """The JSON part of an answer: drop a <think> block and a ``` / ```json fence."""
    text = re.sub(r"<think>.*?</think>", "", str(text), flags=re.S).strip()
    m = re.search(r"```(?:json)?\s*(.*?)```", text, flags=re.S | re.I)
    return m.group(1).strip() if m else text


def parse_keyframe_answer(text: str, num_frames: int, shown: list[int] | None = None) -> list[int]:
    """Validate a VLM answer and return its keyframes, sorted and unique.

    Args:
        text: the answer's content.
        num_frames: frames in the video; every keyframe must be in [0, num_frames - 1].
        shown: indices sent to the VLM; when given, every keyframe must be one of them.

    Raises:
        KeyframeAnnotationError: not JSON, wrong schema, or offending indices (named).
    """
    expected = 'expected {"keyframes": [int, ...]}'
    try:
        doc = json.loads(strip_fence(text))
    except json.JSONDecodeError as e:
        raise KeyframeAnnotationError(
            f"VLM answer is not JSON ({e.msg}); {expected}; answer: {snippet(text)}"
        ) from None
    frames = doc.get("keyframes") if isinstance(doc, dict) else doc
    if not isinstance(frames, list) or not frames:
        raise KeyframeAnnotationError(
            f"VLM answer has no non-empty keyframe list; {expected}; answer: {snippet(text)}"
        )
    not_int = [x for x in frames if not isinstance(x, int) or isinstance(x, bool)]
    if not_int:
        raise KeyframeAnnotationError(
            f"VLM keyframes must be integers, got {not_int[:10]}; answer: {snippet(text)}"
        )
    outside = sorted({x for x in frames if not 0 <= x < num_frames})
    if outside:
        raise KeyframeAnnotationError(
            f"VLM keyframes {outside} outside the video's frames [0, {num_frames - 1}]; "
            f"answer: {snippet(text)}"
        )
    unshown = sorted(set(frames) - set(shown)) if shown is not None else []
    if unshown:
        raise KeyframeAnnotationError(
            f"VLM keyframes {unshown} are not among the frames shown ({format_ids(shown)} "
            f"of [0, {num_frames - 1}]); set annotator.allow_unshown=true to accept them; "
            f"answer: {snippet(text)}"
        )
    return sorted(set(frames))


def encode_jpeg(rgb: np.ndarray, quality: int) -> bytes:
    """RGB uint8 image to JPEG bytes."""
    import cv2

    ok, buf = cv2.imencode(
        ".jpg", np.ascontiguousarray(rgb[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, quality]
    )
    if not ok:
        raise AnnotatorError("JPEG encoding failed")
    return buf.tobytes()


def build_messages(task: str, shown: list[int], jpegs: list[bytes]) -> list[dict]:
    """Chat messages in the paper's order: task text, instruction, then labelled frames."""
    user: list[dict] = [
        {"type": "text", "text": USER_PROMPT.format(task=task, count=len(shown), indices=shown)},
        {"type": "text", "text": FINAL_PROMPT},
    ]
    for index, jpeg in zip(shown, jpegs, strict=True):
        url = "data:image/jpeg;base64," + base64.b64encode(jpeg).decode("ascii")
        user.append({"type": "text", "text": FRAME_LABEL.format(index=index)})
        user.append({"type": "image_url", "image_url": {"url": url}})
    return [{"role": "system", "content": SYSTEM_PROMPT}, {"role": "user", "content": user}]


def answer_text(response: dict) -> str:
    """The assistant's text from a chat-completions response."""
    try:
        content = response["choices"][0]["message"]["content"]
    except (KeyError, IndexError, TypeError):
        raise KeyframeAnnotationError(
            f"endpoint reply has no choices[0].message.content: {snippet(json.dumps(response))}"
        ) from None
    if isinstance(content, list):  # some servers return content parts
        content = "".join(p.get("text", "") for p in content if isinstance(p, dict))
    return str(content or "")


@dataclass
class KeyframeAnnotation:
    """One video's keyframes from the VLM.

    Attributes:
        keyframes: sorted frame indices.
        shown: the frame indices sent.
        model: the VLM's name; `source` is "vlm:<model>".
        key: cache key (model and prompt hash).
        answer: the raw answer text.
        cached: True when no request was made.
    """

    keyframes: list[int]
    shown: list[int]
    model: str
    key: str
    answer: str
    cached: bool = False

    @property
    def source(self) -> str:
        return f"vlm:{self.model}"


@dataclass
class KeyframeAnnotator:
    """Annotates demo videos with keyframes through an OpenAI-compatible endpoint.

    Built from the `annotator` config node (``annotator.base_url=...``).

    Args:
        base_url: e.g. ``http://localhost:8000/v1``; requests go to ``{base_url}/chat/completions``.
        model: model name sent in the request (the paper used gpt-5.4-mini).
        api_key: bearer token; if empty, read from the environment variable `api_key_env`.
        api_key_env: environment variable holding the key.
        timeout_s: per-request timeout.
        retries: extra attempts after a connection error, HTTP 429 or 5xx.
        camera: which camera's video is annotated (the paper's models watch "front").
        sample_fps: frames per second shown to the VLM.
        max_frames: cap on frames shown, or None.
        max_side: longest image side sent, or None for stored size.
        jpeg_quality: JPEG quality of the images sent.
        allow_unshown: accept in-range keyframes that were not among the frames shown.
        cache_dir: where answers are cached; None means inside each demo folder.
        extra_body: extra request fields (e.g. {"temperature": 0}).
    """

    base_url: str | None = None
    model: str = "gpt-5.4-mini"
    api_key: str | None = None
    api_key_env: str = "OPENAI_API_KEY"
    timeout_s: float = 120.0
    retries: int = 1
    camera: str = "front"
    sample_fps: float = 2.0
    max_frames: int | None = None
    max_side: int | None = 640
    jpeg_quality: int = 90
    allow_unshown: bool = False
    cache_dir: str | None = None
    extra_body: dict = field(default_factory=dict)

    def __post_init__(self):
        # Hydra passes a DictConfig here; a plain dict keeps the request and hash JSON-able.
        self.extra_body = dict(self.extra_body or {})

    def annotate(self, demo: Demo, task_description: str) -> KeyframeAnnotation:
        """Keyframes of one demo, from the cache if this model and prompt answered before.

        Raises:
            VLMNotConfiguredError: not cached and no `base_url`.
            VLMEndpointError: the endpoint failed.
            KeyframeAnnotationError: the answer is invalid (nothing is cached then).
        """
        shown = vlm_frame_indices(demo.num_frames, demo.fps, self.sample_fps, self.max_frames)
        shown = [int(i) for i in shown]
        key = self.cache_key(task_description, shown)
        hit = read_cache(self.cache_path(demo), key)
        if hit is not None:
            keyframes = self.validate(hit["answer"], demo, shown)
            return KeyframeAnnotation(keyframes, shown, self.model, key, hit["answer"], True)
        if not self.base_url:
            raise VLMNotConfiguredError(not_configured_message(demo))
        jpegs = [encode_jpeg(f, self.jpeg_quality) for f in self.load_frames(demo, shown)]
        answer = self.complete(build_messages(task_description, shown, jpegs))
        keyframes = self.validate(answer, demo, shown)
        entry = {"model": self.model, "camera": self.camera, "shown": shown, "answer": answer}
        write_cache(self.cache_path(demo), key, entry | {"keyframes": keyframes})
        return KeyframeAnnotation(keyframes, shown, self.model, key, answer, False)

    def validate(self, answer: str, demo: Demo, shown: list[int]) -> list[int]:
        return parse_keyframe_answer(answer, demo.num_frames, None if self.allow_unshown else shown)

    def cache_key(self, task_description: str, shown: list[int]) -> str:
        """``<model>:<hash>`` of everything that shapes the request except the pixels."""
        prompt = {
            "system": SYSTEM_PROMPT,
            "user": USER_PROMPT.format(task=task_description, count=len(shown), indices=shown),
            "final": FINAL_PROMPT,
            "label": FRAME_LABEL,
            "camera": self.camera,
            "max_side": self.max_side,
            "jpeg_quality": self.jpeg_quality,
            "extra_body": self.extra_body,
        }
        digest = hashlib.sha256(json.dumps(prompt, sort_keys=True).encode()).hexdigest()
        return f"{self.model}:{digest[:16]}"

    def cache_path(self, demo: Demo) -> Path:
        if self.cache_dir is None:
            return demo.path / KEYFRAMES_VLM
        return (
            Path(self.cache_dir)
            / demo.task
            / demo.condition
            / f"{demo.demo_id:03d}.{KEYFRAMES_VLM}"
        )

    def load_frames(self, demo: Demo, shown: list[int]) -> np.ndarray:
        h, w = demo.size
        scale = 1.0 if self.max_side is None else min(1.0, self.max_side / max(h, w))
        size = (max(1, round(h * scale)), max(1, round(w * scale)))
        return demo.frames(self.camera, shown, size=size)

    def complete(self, messages: list[dict]) -> str:
        """POST one chat completion and return the answer text (with retries)."""
        url = self.base_url.rstrip("/") + "/chat/completions"
        body = json.dumps({"model": self.model, "messages": messages, **self.extra_body}).encode()
        headers = {"Content-Type": "application/json"}
        key = self.api_key or os.environ.get(self.api_key_env, "")
        if key:
            headers["Authorization"] = f"Bearer {key}"
        for attempt in range(self.retries + 1):
            try:
                return answer_text(post_json(url, body, headers, self.timeout_s))
            except VLMEndpointError as e:
                if attempt == self.retries or not e.retryable:
                    raise
                time.sleep(min(2.0**attempt, 10.0))
        raise AssertionError("unreachable")


def post_json(url: str, body: bytes, headers: dict, timeout_s: float) -> dict:
    """POST `body` and decode the JSON reply; failures become VLMEndpointError."""
    req = urllib.request.Request(url, data=body, headers=headers, method="POST")
    try:
        with urllib.request.urlopen(req, timeout=timeout_s) as resp:
            raw = resp.read(MAX_RESPONSE_BYTES)
    except urllib.error.HTTPError as e:
        detail = e.read(2000).decode("utf-8", "replace")
        err = VLMEndpointError(f"VLM endpoint {url} answered HTTP {e.code}: {snippet(detail)}")
        err.retryable = e.code == 429 or e.code >= 500
        raise err from None
    except (urllib.error.URLError, TimeoutError, OSError) as e:
        err = VLMEndpointError(
            f"VLM endpoint {url} unreachable ({getattr(e, 'reason', e)}); check annotator.base_url "
            "and that the server is running, or raise annotator.timeout_s"
        )
        err.retryable = True
        raise err from None
    try:
        return json.loads(raw)
    except json.JSONDecodeError:
        raise VLMEndpointError(
            f"VLM endpoint {url} replied with non-JSON: {snippet(raw)}"
        ) from None


def not_configured_message(demo: Demo) -> str:
    return (
        f"no VLM endpoint configured for keyframe annotation of {demo.path}, and no cached "
        "answer for this model and prompt. Set annotator.base_url to any OpenAI-compatible "
        "server, e.g. annotator.base_url=http://localhost:8000/v1 annotator.model=<name> "
        "(vLLM serving a Qwen3-VL model), or annotator.base_url=https://api.openai.com/v1 "
        "with OPENAI_API_KEY set (the paper used gpt-5.4-mini). From the shell: "
        "python -m roboreel.demos annotate ... --base-url URL --model NAME"
    )


def read_cache(path: Path, key: str) -> dict | None:
    """The cached entry for `key`, or None (an unreadable cache counts as empty)."""
    try:
        entry = json.loads(path.read_text())["entries"][key]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return entry if isinstance(entry, dict) and "answer" in entry else None


def write_cache(path: Path, key: str, entry: dict) -> None:
    """Add `entry` under `key`, writing atomically (a crash leaves the old file)."""
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        doc = None
    if not isinstance(doc, dict) or not isinstance(doc.get("entries"), dict):
        doc = {"entries": {}}
    doc["entries"][key] = entry | {"created": datetime.now(UTC).isoformat(timespec="seconds")}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(doc, indent=1))
    tmp.replace(path)


def save_keyframes(demo: Demo, annotation: KeyframeAnnotation, force: bool = False) -> Path:
    """Write an annotation as the demo's keyframes.json (source "vlm:<model>").

    Raises:
        FileExistsError: keyframes.json holds ground truth and `force` is False.
    """
    path = demo.path / KEYFRAMES
    if path.is_file() and not force:
        source = json.loads(path.read_text()).get("source", "")
        if source == "ground_truth":
            raise FileExistsError(f"{path} holds ground-truth keyframes; pass force to replace")
    doc = {"keyframes": annotation.keyframes, "source": annotation.source, "events": []}
    tmp = path.with_name(f".{KEYFRAMES}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(doc, indent=1))
    tmp.replace(path)
    return path
