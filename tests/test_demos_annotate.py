"""Keyframe annotation against a fake OpenAI-compatible endpoint on loopback."""

from __future__ import annotations

import base64
import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import numpy as np
import pytest

from roboreel.demos import (
    Demo,
    DemoWriter,
    KeyframeAnnotationError,
    KeyframeAnnotator,
    VLMEndpointError,
    VLMNotConfiguredError,
    parse_keyframe_answer,
    save_keyframes,
    vlm_frame_indices,
)
from roboreel.demos.annotate import SYSTEM_PROMPT

# 61 frames at 30 fps = 2 s: shown at 2 fps are frames 0, 15, 30, 45, 60.
NUM_FRAMES = 61
SHOWN = [0, 15, 30, 45, 60]


class FakeVLM(BaseHTTPRequestHandler):
    """Answers POST /v1/chat/completions with the server's next canned reply."""

    def do_POST(self):  # noqa: N802 - http.server's naming
        length = int(self.headers["Content-Length"])
        body = json.loads(self.rfile.read(length))
        self.server.requests.append(
            {"path": self.path, "headers": dict(self.headers), "body": body}
        )
        status, content = self.server.replies.pop(0)
        payload = {"choices": [{"message": {"role": "assistant", "content": content}}]}
        data = json.dumps(payload if status == 200 else {"error": content}).encode()
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)

    def log_message(self, *args):
        pass


@pytest.fixture
def server():
    srv = ThreadingHTTPServer(("127.0.0.1", 0), FakeVLM)
    srv.requests, srv.replies = [], []
    thread = threading.Thread(target=srv.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    thread.start()
    yield srv
    srv.shutdown()
    srv.server_close()


@pytest.fixture
def demo(tmp_path):
    with DemoWriter(tmp_path, "push_cube", "ND", 80, cameras=("front",), source="test") as w:
        for t in range(NUM_FRAMES):
            w.add_frame({"front": np.full((48, 64, 3), 4 * t, np.uint8)})
    return Demo(tmp_path / "push_cube" / "ND" / "080")


def annotator(server, **kw) -> KeyframeAnnotator:
    url = f"http://127.0.0.1:{server.server_address[1]}/v1"
    return KeyframeAnnotator(
        **{"base_url": url, "model": "fake-vl", "api_key": "sk-test", "timeout_s": 5, **kw}
    )


def test_frames_shown_at_two_fps():
    assert vlm_frame_indices(NUM_FRAMES, 30).tolist() == SHOWN
    # 248 frames (8.27 s): 17 frames, both ends included, about 15 apart.
    idx = vlm_frame_indices(248, 30)
    assert len(idx) == 17 and idx[0] == 0 and idx[-1] == 247
    assert vlm_frame_indices(248, 30, max_frames=4).tolist() == [0, 82, 165, 247]


def test_good_answer_is_parsed_and_cached(server, demo):
    server.replies.append((200, '```json\n{"keyframes": [60, 0, 30, 30]}\n```'))
    ann = annotator(server).annotate(demo, "push the cube to the target")
    assert ann.keyframes == [0, 30, 60] and not ann.cached and ann.source == "vlm:fake-vl"
    (req,) = server.requests
    assert req["path"] == "/v1/chat/completions"
    assert req["headers"]["Authorization"] == "Bearer sk-test"
    body = req["body"]
    assert body["model"] == "fake-vl" and body["messages"][0]["content"] == SYSTEM_PROMPT
    parts = body["messages"][1]["content"]
    assert parts[0]["text"].startswith("Task: push the cube to the target. Below are 5 frames")
    assert str(SHOWN) in parts[0]["text"]
    labels = [p["text"] for p in parts[2::2]]
    assert labels == [f"Frame {i}:" for i in SHOWN]
    url = parts[3]["image_url"]["url"]
    assert url.startswith("data:image/jpeg;base64,")
    assert base64.b64decode(url.split(",", 1)[1])[:2] == b"\xff\xd8"
    # Second call: answered from the cache, no request, and no endpoint needed.
    again = annotator(server).annotate(demo, "push the cube to the target")
    assert again.cached and again.keyframes == [0, 30, 60] and len(server.requests) == 1
    offline = KeyframeAnnotator(base_url=None, model="fake-vl")
    assert offline.annotate(demo, "push the cube to the target").keyframes == [0, 30, 60]
    assert (demo.path / "keyframes.vlm.json").is_file()
    # Another model (or prompt) is another cache entry.
    server.replies.append((200, '{"keyframes": [15]}'))
    other = annotator(server, model="other-vl").annotate(demo, "push the cube to the target")
    assert other.keyframes == [15] and len(server.requests) == 2
    save_keyframes(demo, ann)
    assert json.loads((demo.path / "keyframes.json").read_text())["source"] == "vlm:fake-vl"


def test_invalid_json_is_rejected_and_not_cached(server, demo, tmp_path):
    server.replies += [(200, "The keyframes are 0 and 30."), (200, '{"keyframes": [0]}')]
    vlm = annotator(server, cache_dir=str(tmp_path / "cache"))
    with pytest.raises(KeyframeAnnotationError, match="not JSON.*The keyframes are 0 and 30"):
        vlm.annotate(demo, "push the cube")
    assert vlm.annotate(demo, "push the cube").keyframes == [0]  # asked again
    assert len(server.requests) == 2
    assert (tmp_path / "cache" / "push_cube" / "ND" / "080.keyframes.vlm.json").is_file()


def test_out_of_range_and_unshown_indices(server, demo):
    server.replies += [(200, '{"keyframes": [0, 75, -1]}'), (200, '{"keyframes": [0, 31]}')]
    with pytest.raises(KeyframeAnnotationError, match=r"\[-1, 75\] outside .*\[0, 60\]"):
        annotator(server).annotate(demo, "push the cube")
    with pytest.raises(KeyframeAnnotationError, match=r"\[31\] are not among the frames shown"):
        annotator(server).annotate(demo, "push the cube")
    server.replies.append((200, '{"keyframes": [0, 31]}'))
    lenient = annotator(server, allow_unshown=True)
    assert lenient.annotate(demo, "push the cube").keyframes == [0, 31]


def test_no_endpoint_and_http_errors(server, demo):
    with pytest.raises(VLMNotConfiguredError, match="annotator.base_url="):
        KeyframeAnnotator(base_url=None).annotate(demo, "push the cube")
    server.replies.append((500, "overloaded"))
    with pytest.raises(VLMEndpointError, match="HTTP 500.*overloaded"):
        annotator(server, retries=0).annotate(demo, "push the cube")


def test_parse_rules():
    assert parse_keyframe_answer("<think>hmm</think>[3, 1]", 10) == [1, 3]
    assert parse_keyframe_answer('```\n{"keyframes": [2]}\n```', 10, shown=[0, 2]) == [2]
    for bad, why in [
        ('{"keyframes": []}', "non-empty"),
        ('{"frames": [1]}', "non-empty"),
        ('{"keyframes": [1.5, "2"]}', "integers"),
        ('{"keyframes": [true]}', "integers"),
    ]:
        with pytest.raises(KeyframeAnnotationError, match=why):
            parse_keyframe_answer(bad, 10)


def test_cli_annotate_without_endpoint(demo, capsys):
    from roboreel.demos.__main__ import main

    root = str(demo.path.parents[2])
    assert main(["annotate", root, "push_cube", "ND", "--ids", "80"]) == 1
    assert "annotator.base_url=" in capsys.readouterr().err
