"""A fake OpenAI-compatible endpoint on 127.0.0.1, for tests and dry runs without a VLM.

It answers ``POST /v1/chat/completions`` from a script of replies, then from a responder
function, and records every request (so a test can count them). It is bounded: it stops by
itself after `lifetime_s` seconds or `max_requests` requests, so a test that forgets it cannot
hang a CI job.

    with FakeEndpoint([Reply('{"keyframes": [0, 30]}'), Reply(status=503)]) as fake:
        VLMClient(base_url=fake.url, ...)

Script entries (`Reply`): an answer text, an HTTP error status with a message, a refusal, a
delay before answering (longer than the client's timeout: a timeout), or ``content=""``.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer


@dataclass
class Reply:
    """One scripted answer: `content` with `status` 200, else an error body `content`."""

    content: str = ""
    status: int = 200
    refusal: str | None = None
    delay_s: float = 0.0


class FakeEndpoint:
    """An OpenAI-compatible chat-completions server on loopback, scripted.

    Args:
        script: replies given in order, one per request.
        responder: after the script, ``responder(request_body) -> Reply``; None answers 503.
        lifetime_s: the server stops this many seconds after it starts.
        max_requests: requests after this many are answered 503 without being scripted.
    """

    def __init__(self, script: list[Reply] | None = None,
                 responder: Callable[[dict], Reply] | None = None,
                 lifetime_s: float = 120.0, max_requests: int = 1000):
        self.script = list(script or [])
        self.responder = responder
        self.lifetime_s = lifetime_s
        self.max_requests = max_requests
        self.requests: list[dict] = []
        self._lock = threading.Lock()
        self._server: ThreadingHTTPServer | None = None
        self._stopped = False

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self._server.server_address[1]}/v1"

    def __enter__(self) -> FakeEndpoint:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def start(self) -> None:
        self._server = ThreadingHTTPServer(("127.0.0.1", 0), self.handler())
        self._server.daemon_threads = True
        threading.Thread(target=self._server.serve_forever, kwargs={"poll_interval": 0.05},
                         daemon=True).start()
        self._timer = threading.Timer(self.lifetime_s, self.stop)
        self._timer.daemon = True
        self._timer.start()

    def stop(self) -> None:
        with self._lock:
            if self._server is None or self._stopped:
                return
            self._stopped = True
        self._timer.cancel()
        self._server.shutdown()
        self._server.server_close()

    def next_reply(self, body: dict) -> Reply:
        with self._lock:
            self.requests.append(body)
            if len(self.requests) > self.max_requests:
                return Reply(f"fake endpoint: more than {self.max_requests} requests", 503)
            if self.script:
                return self.script.pop(0)
        if self.responder is None:
            return Reply("fake endpoint: script exhausted", 503)
        return self.responder(body)

    def handler(self):
        fake = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self):  # noqa: N802 - http.server's naming
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                body["_headers"] = {k.lower(): v for k, v in self.headers.items()}
                reply = fake.next_reply(body)
                if reply.delay_s:
                    time.sleep(reply.delay_s)
                self.answer(reply, body.get("model", "fake"))

            def answer(self, reply: Reply, model: str) -> None:
                if reply.status == 200:
                    message = {"role": "assistant", "content": reply.content,
                               "refusal": reply.refusal}
                    payload = {"id": "fake", "object": "chat.completion", "created": 0,
                               "model": model, "choices": [{"index": 0, "message": message,
                                                            "finish_reason": "stop"}]}
                else:
                    payload = {"error": {"message": reply.content, "type": "fake",
                                         "code": reply.status}}
                data = json.dumps(payload).encode()
                try:
                    self.send_response(reply.status)
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(data)))
                    self.send_header("retry-after-ms", "10")  # keeps the client's back-off short
                    self.end_headers()
                    self.wfile.write(data)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the client timed out and hung up

            def log_message(self, *args):
                pass

        return Handler
