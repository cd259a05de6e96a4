"""A fake openpi policy server on 127.0.0.1: openpi's websocket protocol, scripted answers.

As openpi's ``WebsocketPolicyServer``: on connect it sends its metadata (msgpack-numpy); then
each binary frame is an observation, answered with ``{"actions": (H, D), "server_timing":
{"infer_ms": ...}}``; an exception in the responder is sent as a text frame (the traceback,
as openpi does) and the connection is closed. It is bounded: it stops by itself after
`lifetime_s`, so a test cannot hang on it.

Responders (``responder(obs) -> dict``): `Replay` plays back recorded action chunks (e.g. the
oracle's on a bank entry), `Silent` never answers (a timeout), `Failing` raises (a server
error), `WrongShape` sends (H, 7) actions; `Sequence` chains them call by call.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections.abc import Callable

import numpy as np


class Replay:
    """Plays `chunks` in order, then holds the last action; records what it was shown."""

    def __init__(self, chunks: list[np.ndarray]):
        self.chunks, self.calls, self.seen = [np.asarray(c, np.float32) for c in chunks], 0, []

    def __call__(self, obs: dict) -> dict:
        self.seen.append({k: v.tolist() if getattr(v, "size", 99) <= 64 else getattr(v, "shape", v)
                          for k, v in obs.items()})  # small arrays by value, images by shape
        chunk = self.chunks[self.calls] if self.calls < len(self.chunks) else self.chunks[-1][-1:]
        self.calls += 1
        return {"actions": chunk}


class Silent:
    """Never answers within `seconds`."""

    def __init__(self, seconds: float = 5.0):
        self.seconds = seconds

    def __call__(self, obs: dict) -> dict:
        time.sleep(self.seconds)
        return {"actions": np.zeros((1, 8), np.float32)}


class Failing:
    def __call__(self, obs: dict) -> dict:
        raise RuntimeError("CUDA out of memory (fake server)")


class WrongShape:
    def __call__(self, obs: dict) -> dict:
        return {"actions": np.zeros((4, 7), np.float32)}


class Sequence:
    """Call k is answered by ``responders[k]`` (the last one after that)."""

    def __init__(self, *responders):
        self.responders, self.calls = responders, 0

    def __call__(self, obs: dict) -> dict:
        responder = self.responders[min(self.calls, len(self.responders) - 1)]
        self.calls += 1
        return responder(obs)


class FakeOpenpiServer:
    """Serves `responder` over openpi's protocol on 127.0.0.1 (``with FakeOpenpiServer(r) as s: s.uri``).

    Args:
        responder: observation dict -> reply dict.
        metadata: what the server announces on connect.
        lifetime_s: the server stops this many seconds after it starts.
    """

    def __init__(self, responder: Callable[[dict], dict], metadata: dict | None = None, lifetime_s: float = 120.0):
        self.responder, self.lifetime_s = responder, lifetime_s
        self.metadata = metadata if metadata is not None else {"policy": "fake-pi05"}
        self.requests = 0
        self.authorization: list[str | None] = []  # each connection's Authorization header

    def __enter__(self) -> FakeOpenpiServer:
        from websockets.sync.server import serve

        self._server = serve(self.handle, "127.0.0.1", 0, compression=None, max_size=None)
        self.uri = f"ws://127.0.0.1:{self._server.socket.getsockname()[1]}"
        threading.Thread(target=self._server.serve_forever, daemon=True).start()
        self._timer = threading.Timer(self.lifetime_s, self._server.shutdown)
        self._timer.daemon = True
        self._timer.start()
        return self

    def __exit__(self, *exc) -> None:
        self._timer.cancel()
        self._server.shutdown()

    def handle(self, ws) -> None:
        from openpi_client import msgpack_numpy
        from websockets.exceptions import ConnectionClosed

        self.authorization.append(ws.request.headers.get("Authorization"))
        packer = msgpack_numpy.Packer()
        ws.send(packer.pack(self.metadata))
        while True:
            try:
                obs = msgpack_numpy.unpackb(ws.recv())
            except ConnectionClosed:
                return
            self.requests += 1
            t0 = time.perf_counter()
            try:
                reply = self.responder(obs)
            except Exception:  # noqa: BLE001  (openpi: send the traceback, then close)
                ws.send(traceback.format_exc())
                ws.close(1011, "Internal server error. Traceback included in previous frame.")
                return
            reply = {**reply, "server_timing": {"infer_ms": 1000 * (time.perf_counter() - t0)}}
            try:
                ws.send(packer.pack(reply))
            except ConnectionClosed:  # the client timed out and left
                return
