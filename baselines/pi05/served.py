"""pi0.5 served by openpi: the policy speaks openpi's websocket protocol (`openpi-client`).

A checkpoint served on a GPU host with openpi's ``scripts/serve_policy.py`` is evaluated by this
runner unchanged: on connect the server sends its metadata; each `infer(obs)` sends one
observation (a msgpack-numpy dict) and gets ``{"actions": (H, D), ...}`` back. openpi serves one
observation at a time, so a batch of sub-envs is asked in turn over one connection.

Observation keys and sizes are config (`obs_keys`, `image_size`), defaulting to what the paper's
policy reads: front and wrist images (uint8, 224x224), the state, the prompt and, for the
video-conditioned rows, the demo frames with their frame numbers.

Failures never hang a run and never stop it: connection refused, a server error (openpi sends
the traceback as a text frame, then closes), a timeout, or actions of the wrong shape raise
`ServedPolicyError` with the server's message, which the rollout loop records as a
`policy_error`; the broken connection is dropped and the next call connects afresh.
"""

from __future__ import annotations

import json
import logging
import os

import numpy as np

from baselines.pi05.inputs import DemoFrames, Prompt, state_vector, watches
from roboreel.policies.base import ACTION_DIM, EnvSpec, Policy
from roboreel.training.data import resize_images

log = logging.getLogger("roboreel")

DEFAULT_KEYS = {"images": {"observation/image": "front", "observation/wrist_image": "hand"},
                "state": "observation/state", "prompt": "prompt",
                "demo_frames": "observation/demo_frames", "demo_frame_ids": "observation/demo_frame_ids"}


class ServedPolicyError(RuntimeError):
    """The policy server could not be reached or gave no usable answer; the message says why."""


def openpi_client(uri: str, api_key: str | None, connect_timeout_s: float, timeout_s: float):
    """openpi-client's `WebsocketClientPolicy`, with timeouts on connecting and on each reply."""
    import websockets.sync.client
    from openpi_client import msgpack_numpy
    from openpi_client.websocket_client_policy import WebsocketClientPolicy

    class TimedWebsocketClientPolicy(WebsocketClientPolicy):
        def _wait_for_server(self):  # 0.1.2 connects with no reply timeout: a dead server hangs
            headers = {"Authorization": f"Api-Key {api_key}"} if api_key else None
            conn = websockets.sync.client.connect(self._uri, compression=None, max_size=None,
                                                  additional_headers=headers, open_timeout=connect_timeout_s)
            return conn, msgpack_numpy.unpackb(conn.recv(timeout=connect_timeout_s))

        def infer(self, obs: dict) -> dict:
            self._ws.send(self._packer.pack(obs))
            response = self._ws.recv(timeout=timeout_s)
            if isinstance(response, str):  # openpi's server sends its traceback as text
                raise ServedPolicyError(f"policy server error: {response.strip()[-600:]}")
            return msgpack_numpy.unpackb(response)

        def close(self):
            self._ws.close()

    return TimedWebsocketClientPolicy(uri)


class ServedPi05Policy(Policy):
    """Args:
        uri: the server, ``ws://host:port`` (openpi's default port is 8000).
        api_key_env: the environment variable whose value, when set, is sent as
            ``Authorization: Api-Key ...`` (read at connecting, so the key is in no config file).
        connect_timeout_s, timeout_s: limits on connecting and on each answer.
        cameras: the robot cameras sent, in `obs_keys.images` order of their values.
        obs_keys: the observation's key names (see `DEFAULT_KEYS`); a null key is not sent.
        image_size: (h, w) of the robot images sent.
        state: proprio parts sent as the state (`PROPRIO_LAYOUT` names).
        prompt: a `Prompt` (fixed text, the task description, or the VLM instruction).
        demo: a `DemoFrames`, or None for the language-conditioned rows (no video sent).
        execute_steps: how many actions of each returned chunk run before asking again (null: all).
        name: the row's name, for the records.
    """

    observations = ("proprio", "images")
    watches = staticmethod(watches)  # the config's rule (inputs.watches), told before it is built

    def __init__(self, uri: str = "ws://localhost:8000", api_key_env: str | None = "OPENPI_API_KEY",
                 connect_timeout_s: float = 10.0, timeout_s: float = 30.0,
                 obs_keys: dict | None = None, image_size=(224, 224), state=("qpos",),
                 prompt: Prompt | None = None, demo: DemoFrames | None = None,
                 execute_steps: int | None = None, name: str = "pi05"):
        self.uri, self.api_key_env, self.name = uri, api_key_env, name
        self.connect_timeout_s, self.timeout_s = float(connect_timeout_s), float(timeout_s)
        self.keys = {**DEFAULT_KEYS, **dict(obs_keys or {})}
        self.keys["images"] = dict(self.keys["images"] or {})
        self.cameras = tuple(self.keys["images"].values())
        self.image_size, self.state = tuple(image_size), tuple(state)
        self.prompt, self.demo = prompt or Prompt(), demo
        self.uses_demo = demo is not None or self.prompt.source == "instruction"  # the VLM watches it
        self.execute_steps = execute_steps
        self._client, self.metadata, self.connect_error = None, None, None

    def setup(self, spec: EnvSpec) -> None:
        super().setup(spec)
        self.episodes: list[dict | None] = [None] * spec.num_envs
        try:
            self.client()
        except ServedPolicyError as e:  # every rollout will record it; the run goes on
            self.connect_error = str(e)
            log.warning("%s: every rollout of this run will record it as a policy_error", e)

    def client(self):
        if self._client is None:
            try:
                key = os.environ.get(self.api_key_env) if self.api_key_env else None
                self._client = openpi_client(self.uri, key, self.connect_timeout_s, self.timeout_s)
            except Exception as e:  # noqa: BLE001  (refused, timed out, not an openpi server)
                raise ServedPolicyError(f"policy server {self.uri} unreachable ({type(e).__name__}: {e}); "
                                        "start it (openpi: scripts/serve_policy.py) or set policy.server.uri, then "
                                        "eval.retry_errors=true runs these rollouts again") from None
            self.metadata = self._client.get_server_metadata()
        return self._client

    def reset(self, episodes, env_idx) -> None:
        for ep, i in zip(episodes, env_idx, strict=True):
            state = {"prompt": self.prompt(ep)}
            if self.demo is not None:
                state["frames"], state["frame_ids"] = self.demo(ep.demo, ep.seed)
            self.episodes[int(i)] = state

    def observation(self, obs: dict, b: int, i: int) -> dict:
        keys, ep = self.keys, self.episodes[i]
        out = {key: resize_images(np.asarray(obs["images"][cam][b : b + 1]), self.image_size)[0]
               for key, cam in keys["images"].items()}
        named = {"state": state_vector(obs["proprio"][b], self.state), "prompt": ep["prompt"]}
        if self.demo is not None:
            named |= {"demo_frames": ep["frames"], "demo_frame_ids": ep["frame_ids"]}
        out |= {keys[k]: v for k, v in named.items() if keys.get(k)}
        return out

    def act(self, obs: dict, env_idx) -> list[np.ndarray]:
        return [self.infer(self.observation(obs, b, int(i))) for b, i in enumerate(env_idx)]

    def infer(self, observation: dict) -> np.ndarray:
        try:
            reply = self.client().infer(observation)
        except ServedPolicyError:
            self.drop()
            raise
        except Exception as e:  # noqa: BLE001  (closed socket, timeout, bad frame: reconnect next call)
            self.drop()
            raise ServedPolicyError(f"policy server {self.uri}: {type(e).__name__}: {e} "
                                    f"(timeout policy.server.timeout_s={self.timeout_s:g})") from None
        actions = np.asarray(reply.get("actions") if isinstance(reply, dict) else None, dtype=np.float32)
        if actions.ndim != 2 or actions.shape[1] != ACTION_DIM or not len(actions):
            self.drop()  # a server answering for another robot: ask afresh next time
            raise ServedPolicyError(f"policy server {self.uri} sent actions of shape {actions.shape}; expected "
                                    f"(H, {ACTION_DIM}) absolute joint targets (7 arm joints + gripper)")
        return actions[: self.execute_steps] if self.execute_steps else actions

    def drop(self) -> None:
        if self._client is not None:
            try:
                self._client.close()
            except Exception:  # noqa: BLE001  (already closed)
                pass
        self._client = None

    def provenance(self) -> dict:
        meta = json.dumps(self.metadata, default=str, sort_keys=True)[:500] if self.metadata is not None else None
        return {"served_by": self.uri, "server_metadata": meta, "weights": "served by openpi"} | (
            {"connect_error": self.connect_error} if self.connect_error else {})

    def close(self) -> None:
        self.drop()
