"""One client for every VLM step: keyframes, instructions, plans.

Any OpenAI-compatible chat-completions endpoint (vLLM, Ollama, llama.cpp's server, a hosted
API) through the `openai` package. Frames go as JPEG data-URL images. Every valid answer is
cached on disk, keyed by what shapes it (the video, the frame ids, the prompt, the model and
the image settings), with the raw reply, so a sweep over a warm cache needs no endpoint.

Decisions:

* Retries: the `openai` client's own (connection errors, timeouts, 408/409/429/5xx, with
  exponential back-off that honours ``Retry-After``); `max_retries` extra attempts.
* An answer the caller's parser rejects is never cached: the next run asks again.
* The key leaves the pixels out (hashing decoded frames would make a cache lookup decode the
  video); the video is named by its folder, which the dataset never rewrites in place.
* ``base_url`` and the model may come from the environment (``ROBOREEL_VLM_BASE_URL``,
  ``ROBOREEL_VLM_MODEL``, set in `conf/vlm/default.yaml`); the key from `api_key_env`. A local
  server needs no key, so an absent one is sent as ``"EMPTY"`` (what vLLM expects).
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from roboreel.policies.base import NotAttempted

T = TypeVar("T")


class VLMError(RuntimeError):
    """A VLM step failed; the message says why and what to do."""


class VLMNotConfiguredError(VLMError, NotAttempted):
    """No endpoint is configured and the answer is not cached (the job stops: not a rollout's failure)."""


class VLMEndpointError(VLMError, NotAttempted):
    """The endpoint could not be reached, timed out, or answered with an HTTP error, after its retries.

    The job stops (a server being down is not the policy failing the task); rerunning it
    once the endpoint answers runs the rollouts not recorded.
    """


class VLMAnswerError(VLMError):
    """The endpoint answered, but not with what the prompt asks for (the answer is quoted)."""


def snippet(text: Any, limit: int = 300) -> str:
    """The start of a text, quoted, for error messages."""
    text = str(text)
    return repr(text[:limit] + ("..." if len(text) > limit else ""))


def strip_reasoning(text: str) -> str:
    """An answer without a leading ``<think>`` block (reasoning models emit one)."""
    return re.sub(r"<think>.*?</think>", "", str(text), flags=re.S).strip()


@dataclass(frozen=True)
class Frame:
    """An image part of a prompt: frame `index` of the request's video."""

    index: int


@dataclass(frozen=True)
class VLMRequest:
    """One question about one video.

    Attributes:
        video: a stable name of the video (its demo folder and camera).
        purpose: which step asks ("keyframes", "instruction", "plan"); part of the key.
        user: the user message in order: text parts and `Frame` parts.
        system: the system message, or None.
    """

    video: str
    purpose: str
    user: tuple[str | Frame, ...]
    system: str | None = None

    @property
    def frame_ids(self) -> list[int]:
        return [p.index for p in self.user if isinstance(p, Frame)]


@dataclass
class VLMReply:
    """An answer: the raw text, what the caller's parser made of it, and whether it was cached."""

    text: str
    value: Any
    key: str
    model: str
    cached: bool


@dataclass
class VLMClient:
    """Asks an OpenAI-compatible endpoint about videos, through an on-disk answer cache.

    Args:
        base_url: e.g. ``http://localhost:8000/v1``; None: only cached answers are available.
        model: the model name sent with every request.
        api_key: bearer token; if empty, read from the environment variable `api_key_env`.
        api_key_env: environment variable holding the key.
        timeout_s: per-request timeout.
        max_retries: extra attempts after a connection error, timeout, 429 or 5xx.
        max_side: longest image side sent (frames are resized on decode), or None.
        jpeg_quality: JPEG quality of the images sent.
        extra_body: extra request fields, e.g. ``{temperature: 0}``; part of the cache key.
        config_hint: the config path of this client, named in error messages.
    """

    base_url: str | None = None
    model: str = "gpt-5.4-mini"
    api_key: str | None = None
    api_key_env: str = "OPENAI_API_KEY"
    timeout_s: float = 120.0
    max_retries: int = 3
    max_side: int | None = 640
    jpeg_quality: int = 90
    extra_body: dict = field(default_factory=dict)
    config_hint: str = "vlm"

    def __post_init__(self):
        # Hydra passes a DictConfig; a plain dict keeps the request and the key JSON-able.
        self.extra_body = dict(self.extra_body or {})
        self._client = None

    @property
    def configured(self) -> bool:
        return bool(self.base_url)

    def key(self, request: VLMRequest) -> str:
        """``<model>:<hash>`` of everything that shapes the answer except the pixels."""
        shape = {
            "video": request.video,
            "purpose": request.purpose,
            "system": request.system,
            "user": [p if isinstance(p, str) else {"frame": p.index} for p in request.user],
            "max_side": self.max_side,
            "jpeg_quality": self.jpeg_quality,
            "extra_body": self.extra_body,
        }
        digest = hashlib.sha256(json.dumps(shape, sort_keys=True).encode()).hexdigest()
        return f"{self.model}:{digest[:16]}"

    def ask(
        self,
        request: VLMRequest,
        load_frames: Callable[[list[int], tuple[int, int] | None], np.ndarray],
        parse: Callable[[str], T],
        cache: Path,
        frame_size: tuple[int, int] | None = None,
    ) -> VLMReply:
        """The parsed answer to `request`, from `cache` when this model answered it before.

        Args:
            load_frames: (frame ids, (h, w) or None) -> (N, h, w, 3) uint8 RGB frames.
            parse: validates the answer text and returns its value; raises VLMAnswerError.
            cache: the JSON file holding this video's answers.
            frame_size: the video's (h, w), to resize frames to `max_side`.

        Raises:
            VLMNotConfiguredError: not cached and no `base_url`.
            VLMEndpointError: the endpoint failed after the retries.
            VLMAnswerError: `parse` rejected the answer (nothing is cached then).
        """
        key = self.key(request)
        hit = read_cache(cache, key)
        if hit is not None:
            return VLMReply(hit["answer"], parse(hit["answer"]), key, self.model, True)
        if not self.configured:
            raise VLMNotConfiguredError(self.not_configured(request))
        ids = request.frame_ids
        frames = load_frames(ids, self.image_size(frame_size)) if ids else []
        images = dict(zip(ids, (self.data_url(f) for f in frames), strict=True))
        text = self.complete(self.messages(request, images))
        value = parse(text)
        write_cache(cache, key, {"model": self.model, "purpose": request.purpose,
                                 "video": request.video, "frames": ids, "answer": text})
        return VLMReply(text, value, key, self.model, False)

    def image_size(self, size: tuple[int, int] | None) -> tuple[int, int] | None:
        if size is None or self.max_side is None:
            return None
        h, w = size
        scale = min(1.0, self.max_side / max(h, w))
        return max(1, round(h * scale)), max(1, round(w * scale))

    def data_url(self, rgb: np.ndarray) -> str:
        import cv2

        ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(rgb[..., ::-1]),
                               [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
        if not ok:
            raise VLMError("JPEG encoding of a frame failed")
        return "data:image/jpeg;base64," + base64.b64encode(buf.tobytes()).decode("ascii")

    @staticmethod
    def messages(request: VLMRequest, images: dict[int, str]) -> list[dict]:
        parts = [{"type": "text", "text": p} if isinstance(p, str)
                 else {"type": "image_url", "image_url": {"url": images[p.index]}}
                 for p in request.user]
        system = [{"role": "system", "content": request.system}] if request.system else []
        return [*system, {"role": "user", "content": parts}]

    def client(self):
        if self._client is None:
            import openai

            key = self.api_key or os.environ.get(self.api_key_env, "") or "EMPTY"
            self._client = openai.OpenAI(base_url=self.base_url, api_key=key,
                                         timeout=self.timeout_s, max_retries=self.max_retries)
        return self._client

    def complete(self, messages: list[dict]) -> str:
        """One chat completion's answer text; endpoint failures become VLMEndpointError."""
        import openai

        where = f"VLM endpoint {self.base_url} (model {self.model!r})"
        try:
            response = self.client().chat.completions.create(
                model=self.model, messages=messages, extra_body=self.extra_body or None)
        except openai.APITimeoutError:
            raise VLMEndpointError(
                f"{where} timed out after {self.timeout_s:g} s ({self.max_retries} retries); "
                f"raise {self.config_hint}.timeout_s or check the server") from None
        except openai.APIConnectionError as e:
            raise VLMEndpointError(
                f"{where} unreachable ({e.__cause__ or e}); check {self.config_hint}.base_url "
                "and that the server is running") from None
        except openai.APIStatusError as e:
            raise VLMEndpointError(
                f"{where} answered HTTP {e.status_code} after {self.max_retries} retries: "
                f"{snippet(e.message)}") from None
        return answer_text(response, where)

    def not_configured(self, request: VLMRequest) -> str:
        return (
            f"no VLM endpoint configured for the {request.purpose} of {request.video}, and no "
            f"cached answer for model {self.model!r} and this prompt. Set "
            f"{self.config_hint}.base_url to any OpenAI-compatible server (or the environment "
            "variable ROBOREEL_VLM_BASE_URL), e.g. http://localhost:8000/v1 with "
            f"{self.config_hint}.model=<name> (vLLM serving Qwen3-VL), or "
            "https://api.openai.com/v1 with OPENAI_API_KEY set; then fill the cache ahead of a "
            "sweep with python -m roboreel.vlm annotate|instruct suite=<suite> task=<task>"
        )


def answer_text(response, where: str) -> str:
    """The assistant's text; a refusal or an empty answer is a VLMAnswerError."""
    choices = getattr(response, "choices", None) or []
    message = getattr(choices[0], "message", None) if choices else None
    if message is None:
        raise VLMAnswerError(f"{where} sent a reply with no choices[0].message: {snippet(response)}")
    refusal = getattr(message, "refusal", None)
    if refusal:
        raise VLMAnswerError(f"{where} refused: {snippet(refusal)}")
    content = message.content
    if isinstance(content, list):  # some servers send content parts
        content = "".join(p.get("text", "") for p in content if isinstance(p, dict))
    if not str(content or "").strip():
        raise VLMAnswerError(f"{where} sent an empty answer")
    return str(content)


def read_cache(path: Path, key: str) -> dict | None:
    """The cached entry for `key`, or None (an unreadable cache counts as empty)."""
    try:
        entry = json.loads(Path(path).read_text())["entries"][key]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return entry if isinstance(entry, dict) and "answer" in entry else None


def write_cache(path: Path, key: str, entry: dict) -> None:
    """Add `entry` under `key`, writing atomically (a crash leaves the old file)."""
    path = Path(path)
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


def frame_loader(demo, camera: str) -> Callable[[Sequence[int], tuple[int, int] | None], np.ndarray]:
    """`load_frames` for `VLMClient.ask` reading one camera of a `Demo`."""
    return lambda ids, size: demo.frames(camera, list(ids), size=size)
