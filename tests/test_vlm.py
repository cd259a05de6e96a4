"""The one VLM client, against a scripted OpenAI-compatible endpoint on 127.0.0.1."""

from __future__ import annotations

import base64
import json
import socket

import numpy as np
import pytest

from roboreel.demos import Demo, DemoWriter
from roboreel.vlm import (
    FakeEndpoint,
    InstructionWriter,
    KeyframeAnnotator,
    Reply,
    VLMAnswerError,
    VLMClient,
    VLMEndpointError,
    VLMNotConfiguredError,
    parse_instruction,
    parse_keyframe_answer,
    sampled_frames,
    save_keyframes,
)
from roboreel.vlm.instruct import PROMPT
from roboreel.vlm.keyframes import SYSTEM_PROMPT

# 61 frames at 30 fps = 2 s: shown at 2 fps are frames 0, 15, 30, 45, 60.
NUM_FRAMES = 61
SHOWN = [0, 15, 30, 45, 60]


def write_demo(root, task="push_cube", condition="ND", demo_id=80) -> Demo:
    with DemoWriter(root, task, condition, demo_id, cameras=("front",), source="test") as w:
        for t in range(NUM_FRAMES):
            w.add_frame({"front": np.full((48, 64, 3), 4 * t, np.uint8)})
    return Demo(root / task / condition / f"{demo_id:03d}")


@pytest.fixture
def demo(tmp_path):
    return write_demo(tmp_path)


@pytest.fixture
def fake():
    with FakeEndpoint(lifetime_s=60) as f:
        yield f


def client(fake, **kw) -> VLMClient:
    return VLMClient(**{"base_url": fake.url, "model": "fake-vl", "api_key": "sk-test",
                        "timeout_s": 5, "max_retries": 0, **kw})


def keyframer(fake, **kw) -> KeyframeAnnotator:
    return KeyframeAnnotator(client(fake, **kw.pop("client", {})), **kw)


def test_frames_shown_at_two_fps():
    assert sampled_frames(NUM_FRAMES, 30).tolist() == SHOWN
    # 248 frames (8.27 s): 17 frames, both ends included, about 15 apart.
    idx = sampled_frames(248, 30)
    assert len(idx) == 17 and idx[0] == 0 and idx[-1] == 247
    assert sampled_frames(248, 30, max_frames=4).tolist() == [0, 82, 165, 247]


def test_keyframes_request_answer_and_cache(fake, demo):
    fake.script.append(Reply('```json\n{"keyframes": [60, 0, 30, 30]}\n```'))
    reply = keyframer(fake).annotate(demo, "push the cube to the target")
    assert reply.value == [0, 30, 60] and not reply.cached
    (req,) = fake.requests
    assert req["_headers"]["authorization"] == "Bearer sk-test"
    assert req["model"] == "fake-vl" and req["messages"][0]["content"] == SYSTEM_PROMPT
    parts = req["messages"][1]["content"]
    assert parts[0]["text"].startswith("Task: push the cube to the target. Below are 5 frames")
    assert str(SHOWN) in parts[0]["text"]
    assert [p["text"] for p in parts[2::2]] == [f"Frame {i}:" for i in SHOWN]
    url = parts[3]["image_url"]["url"]
    assert url.startswith("data:image/jpeg;base64,")
    assert base64.b64decode(url.split(",", 1)[1])[:2] == b"\xff\xd8"
    # Answered from the cache: no request, and no endpoint needed at all.
    again = keyframer(fake).annotate(demo, "push the cube to the target")
    assert again.cached and again.value == [0, 30, 60] and len(fake.requests) == 1
    offline = KeyframeAnnotator(VLMClient(base_url=None, model="fake-vl", max_retries=0))
    assert offline.annotate(demo, "push the cube to the target").value == [0, 30, 60]
    entry = next(iter(json.loads((demo.path / "keyframes.vlm.json").read_text())["entries"].values()))
    assert entry["frames"] == SHOWN and entry["answer"].startswith("```json")  # the raw reply
    # Another model, prompt or frame set is another entry.
    fake.script += [Reply('{"keyframes": [15]}'), Reply('{"keyframes": [45]}')]
    assert keyframer(fake, client={"model": "other-vl"}).annotate(demo, "push the cube to the target").value == [15]
    assert keyframer(fake).annotate(demo, "push the cube").value == [45]
    assert len(fake.requests) == 3
    save_keyframes(demo, reply)
    assert json.loads((demo.path / "keyframes.json").read_text())["source"] == "vlm:fake-vl"


@pytest.mark.parametrize("bad, why", [
    (Reply("The keyframes are 0 and 30."), "not JSON.*The keyframes are 0 and 30"),
    (Reply('{"frames": [0]}'), "no non-empty keyframe list"),
    (Reply('{"keyframes": [0, 75, -1]}'), r"\[-1, 75\] outside .*\[0, 60\]"),
    (Reply('{"keyframes": [0, 31]}'), r"\[31\] are not among the frames shown"),
    (Reply(""), "empty answer"),
    (Reply("", refusal="I can't help with that."), "refused.*can't help"),
])
def test_bad_replies_are_errors_and_not_cached(fake, demo, tmp_path, bad, why):
    fake.script += [bad, Reply('{"keyframes": [0]}')]
    vlm = keyframer(fake, cache_dir=str(tmp_path / "cache"))
    with pytest.raises(VLMAnswerError, match=why):
        vlm.annotate(demo, "push the cube")
    assert vlm.annotate(demo, "push the cube").value == [0]  # asked again, then cached
    assert len(fake.requests) == 2
    assert (tmp_path / "cache" / "push_cube" / "ND" / "080.keyframes.vlm.json").is_file()


def test_retries_back_off_on_429_and_5xx_then_give_up(fake, demo):
    fake.script += [Reply("slow down", 429), Reply("overloaded", 503), Reply('{"keyframes": [0]}')]
    assert keyframer(fake, client={"max_retries": 2}).annotate(demo, "push").value == [0]
    assert len(fake.requests) == 3
    fake.script += [Reply("broken", 500), Reply("broken", 500)]
    with pytest.raises(VLMEndpointError, match="HTTP 500 after 1 retries.*broken"):
        keyframer(fake, client={"max_retries": 1}).annotate(demo, "push the cube")
    assert len(fake.requests) == 5
    fake.script.append(Reply("no such model", 404))  # not worth a retry
    with pytest.raises(VLMEndpointError, match="HTTP 404"):
        keyframer(fake, client={"max_retries": 3}).annotate(demo, "push the cube")
    assert len(fake.requests) == 6


def test_timeout_refused_connection_and_no_endpoint(fake, demo):
    fake.script.append(Reply('{"keyframes": [0]}', delay_s=2.0))
    with pytest.raises(VLMEndpointError, match="timed out after 0.5 s.*timeout_s"):
        keyframer(fake, client={"timeout_s": 0.5}).annotate(demo, "push the cube")
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    closed = KeyframeAnnotator(VLMClient(base_url=f"http://127.0.0.1:{port}/v1", max_retries=0))
    with pytest.raises(VLMEndpointError, match="unreachable.*base_url"):
        closed.annotate(demo, "push the cube")
    with pytest.raises(VLMNotConfiguredError, match=r"vlm.base_url.*python -m roboreel.vlm"):
        KeyframeAnnotator(VLMClient(base_url=None)).annotate(demo, "push the cube")


def test_instruction_prompt_and_parse(fake, demo):
    fake.script.append(Reply('<think>a cube</think>Instruction: "Push the  blue cube\nonto the target."'))
    writer = InstructionWriter(client(fake), num_frames=4)
    reply = writer.instruct(demo)
    assert reply.value == "Push the blue cube onto the target."
    parts = fake.requests[0]["messages"][0]["content"]  # no system message: the paper's figure
    assert [p["type"] for p in parts] == ["image_url"] * 4 + ["text"] and parts[-1]["text"] == PROMPT
    assert writer.instruct(demo).cached and (demo.path / "instruction.vlm.json").is_file()
    for bad, why in [("I'm sorry, I cannot see the video.", "refused"), ("  ", "empty"),
                     ("x" * 401, "401 characters")]:
        with pytest.raises(VLMAnswerError, match=why):
            parse_instruction(bad)


def test_keyframe_parse_rules():
    assert parse_keyframe_answer("<think>hmm</think>[3, 1]", 10) == [1, 3]
    assert parse_keyframe_answer('```\n{"keyframes": [2]}\n```', 10, shown=[0, 2]) == [2]
    for bad, why in [('{"keyframes": []}', "non-empty"), ('{"keyframes": [1.5, "2"]}', "integers"),
                     ('{"keyframes": [true]}', "integers")]:
        with pytest.raises(VLMAnswerError, match=why):
            parse_keyframe_answer(bad, 10)


def test_fake_endpoint_is_bounded():
    with FakeEndpoint(max_requests=1, responder=lambda body: Reply("ok")) as f:
        c = VLMClient(base_url=f.url, max_retries=0, timeout_s=5)
        assert c.complete([{"role": "user", "content": "hi"}]) == "ok"
        with pytest.raises(VLMEndpointError, match="HTTP 503.*more than 1 requests"):
            c.complete([{"role": "user", "content": "hi"}])
    short = FakeEndpoint(lifetime_s=0.2)
    short.start()
    short._timer.join(2)
    assert short._stopped


def test_cli_fills_the_cache_and_a_warm_pass_asks_nothing(tmp_path, capsys):
    from roboreel.vlm.__main__ import main

    for i in (80, 81):
        write_demo(tmp_path / "human", "pick_cube", "ND", i)
    args = ["instruct", "suite=ND", "task=pick_cube", "split=eval", "ids=80-81",
            f"data.root={tmp_path}"]
    with FakeEndpoint(responder=lambda body: Reply("Lift the blue cube.")) as f:
        assert main([*args, f"vlm.endpoint.base_url={f.url}"]) == 0
        assert len(f.requests) == 2
        assert main([*args, f"vlm.endpoint.base_url={f.url}"]) == 0
        assert len(f.requests) == 2  # warm cache: no request
    assert "0 asked, 2 already cached" in capsys.readouterr().out
    assert main(args) == 0  # no endpoint at all: the sweep's situation
    assert main(["annotate", *args[1:]]) == 1  # nothing cached for this step
    assert "no VLM endpoint configured" in capsys.readouterr().err
