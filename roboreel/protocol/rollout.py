"""The rollout loop: B sub-envs, each running its own episodes from restored bank entries.

One loop serves every executor (one CPU env, a worker's env, the GPU's sub-envs). It owns
the action-chunk queues: each step it asks the policy, once for the batch, only for the
sub-envs whose queue ran dry, executes one action per sub-env still in an episode, and
finishes sub-envs independently (a finished sub-env is masked: on the CPU it is not
stepped, on the GPU it holds its last action). A policy reading an observation history
(`Policy.history_steps` = h) is also handed the observations of the h - 1 steps before each of its
decisions (`Policy.observe`), and no others. A policy or env exception, or a malformed
chunk, ends only the rollouts it concerns, as a recorded `policy_error` / `env_error`;
`NotAttempted` (no VLM endpoint, say) ends the job instead: it is no rollout's result.

Kept thin on purpose: observations are assembled only as the policy declares them, and the
work between two env steps is as little as it can be, because a ManiSkill CPU step leaves the
caches cold and every numpy or torch call after it pays for that. Per step the loop pops one
action row and hands it to the env; a chunk is checked, and its bytes kept for the action
digest, once, when it arrives. With one sub-env (the serial and workers executors) the phases
run one a turn without the batch's per-step dict and lists, for the same records (tested
against two sub-envs). The overhead over a bare ManiSkill loop: docs/executors.md,
results/bench/runner.txt.
"""

from __future__ import annotations

import hashlib
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from math import isfinite

import numpy as np

from roboreel.policies.base import ACTION_DIM, Episode, NotAttempted, Policy
from roboreel.protocol.cell import RolloutSpec


@dataclass
class Outcome:
    """What happened in one episode: exactly the outcome fields of `RolloutRecord`, which takes them whole."""

    success: bool = False
    success_once: bool = False
    shown_task_success: bool | None = None
    steps: int = 0
    seconds: float = 0.0
    failure_reason: str | None = None
    error: str | None = None
    progress: dict = field(default_factory=dict)
    policy_info: dict = field(default_factory=dict)
    latency_ms: float | None = None
    action_sha256: str | None = None
    final_state_sha256: str | None = None


@dataclass
class _Slot:
    """One sub-env's episode in progress."""

    spec: RolloutSpec
    prev: np.ndarray
    t0: float = field(default_factory=time.perf_counter)
    rows: Iterator = iter(())  # the current chunk's rows not yet executed (`left` of them): the queue
    left: int = 0
    out: Outcome = field(default_factory=Outcome)
    sent: bytearray = field(default_factory=bytearray)  # the queued rows' float32 bytes, in order
    calls: int = 0
    latency: float = 0.0

    def pop(self) -> np.ndarray:
        self.left -= 1
        return next(self.rows)


def error_text(exc: BaseException) -> str:
    tb = traceback.format_exception(exc, limit=-2)
    return f"{type(exc).__name__}: {exc} | " + "".join(tb).strip().splitlines()[-1][:300]


_F32 = np.dtype(np.float32)
_ROW = ACTION_DIM * _F32.itemsize  # bytes of one action row


def _as_rows(c) -> np.ndarray | BaseException:
    """A chunk as a float32 array (what the env is handed and the action digest reads); already
    one, it is not touched. An exception (what one sub-env's episode raised) passes through."""
    if type(c) is np.ndarray and c.dtype is _F32:
        return c
    if isinstance(c, BaseException):
        return c
    return np.array(c, dtype=np.float32, order="C")


def split_chunks(chunks, n: int) -> list:
    """The policy's answer as n (T_i, 8) arrays; a wrong batch size fails for the whole call.

    In a list, an entry may be the exception one sub-env's episode raised (that rollout alone
    becomes a `policy_error`; the others go on).
    """
    if isinstance(chunks, (list, tuple)):  # noqa: UP038  (a tuple of types: a union is slower to test)
        arrs = list(map(_as_rows, chunks))
    else:
        arr = _as_rows(chunks)
        if arr.ndim != 3:
            raise ValueError(f"policy returned actions of shape {arr.shape}; (B, T, 8) chunks expected for B={n} sub-envs")
        arrs = list(arr)
    if len(arrs) != n:
        raise ValueError(f"policy returned chunks for {len(arrs)} sub-envs; it was asked for {n} (shape (B, T, 8), B={n})")
    return arrs


def chunk_problem(chunk: np.ndarray, raw: bytes) -> str | None:
    """Why one sub-env's chunk (float32, its bytes `raw`) cannot be executed, or None."""
    shape = chunk.shape
    if len(shape) != 2 or shape[1] != ACTION_DIM or not shape[0]:
        return f"policy returned a chunk of shape {shape} for this sub-env ((T, 8) with T >= 1 expected)"
    # The sum of its values, in double, is finite exactly when each one is (float32's largest cannot add
    # up to an overflow): read from the bytes the digest keeps anyway, with no numpy call (each costs
    # some 30 us right after an env step, on cold caches).
    if isfinite(sum(memoryview(raw).cast("f"))):
        return None
    return "policy returned a non-finite action (NaN or inf) for this sub-env"


class RolloutLoop:
    """Runs planned rollouts over the sub-envs of `envs`.

    Args:
        envs: `CPUEnvs` or `GPUEnvs`.
        policy: a batched policy, already `setup` with `envs`' spec.
        entry: bank entry index -> `BankEntry`.
        episode: (spec, sub-env) -> the `Episode` the policy is shown.
        stop_on_success: end an episode at its first success.
        refill: start a pending rollout in a sub-env as soon as it is free (the CPU); the GPU
            runs one wave of B rollouts at a time.
        recorder: a `videos.FrameRecorder` filming the saved rollouts after each restore and
            step (it only reads what the envs rendered), or None.
        shown_task: spec -> the task whose video the rollout is shown (judged on its final state:
            `Outcome.shown_task_success`), or None where it shows none; None: nothing is judged.
    """

    def __init__(self, envs, policy: Policy, entry: Callable, episode: Callable[[RolloutSpec, int], Episode],
                 stop_on_success: bool = True, refill: bool = True, recorder=None,
                 shown_task: Callable[[RolloutSpec], str | None] | None = None):
        self.envs, self.policy, self.entry, self.episode = envs, policy, entry, episode
        self.shown_task = shown_task
        self.stop_on_success, self.refill, self.recorder = stop_on_success, refill, recorder
        self.wants = tuple(policy.observations)
        self._proprio = "proprio" in self.wants  # the previous action is kept only for a policy reading it
        self.history = int(getattr(policy, "history_steps", 1))  # > 1: also observed the steps before a decision
        self._index: dict[tuple, np.ndarray] = {}

    def run(self, specs: Iterable[RolloutSpec]) -> Iterator[tuple[RolloutSpec, Outcome]]:
        """Yield (spec, outcome) for each planned rollout as it finishes."""
        pending, slots = deque(specs), [None] * self.envs.num_envs
        done = self._done = []  # what a phase finished, handed out before the next phase runs
        if len(slots) == 1 and hasattr(self.envs, "step_one"):
            yield from self._run_one(pending, slots)
            return
        while pending or slots.count(None) < len(slots):
            for phase in (self._start, self._ask, self._step):  # each (slots, pending)
                phase(slots, pending)
                if done:  # out before anything can stop the job (NotAttempted): no record is lost
                    yield from done
                    done.clear()

    def _run_one(self, pending, slots) -> Iterator[tuple[RolloutSpec, Outcome]]:
        """`run` for one sub-env (the serial and workers executors): the same phases in the same
        order (an ask and the step it makes possible in one turn), without the batch's per-step
        dicts and lists (what the loop touches between two env steps is what the runner/bare-loop
        benchmark prices)."""
        done, step, first = self._done, self.envs.step_one, [0]
        while pending or slots[0] is not None:
            slot = slots[0]
            if slot is None:
                self._start(slots, pending)
            else:
                if not slot.left:
                    self._ask(slots, pending, first)
                if slot.left:  # else the ask ended the rollout (a policy error): no step
                    action = slot.pop()
                    res = step(0, action)
                    if self.recorder is not None and not isinstance(res, BaseException):
                        self.recorder.capture([0])
                    self._stepped(slots, 0, action, res)
                    if 0 < slot.left < self.history and slots[0] is slot:
                        self._look(slots, [0])
            if done:
                yield from done
                done.clear()

    def _start(self, slots, pending) -> None:
        if not pending or None not in slots:
            return
        idx = [i for i, s in enumerate(slots) if s is None]
        if not self.refill and len(idx) < len(slots):
            return
        specs = [pending.popleft() for _ in idx[: len(pending)]]
        idx = idx[: len(specs)]
        try:
            self.envs.restore(idx, [self.entry(s.bank_entry) for s in specs])
        except Exception as exc:  # noqa: BLE001
            for i, s in zip(idx, specs, strict=True):
                slots[i] = _Slot(s, np.zeros(ACTION_DIM, np.float32))
                self._done.append(self._end(slots, i, "env_error", error_text(exc)))
            return
        for i, s in zip(idx, specs, strict=True):
            slots[i] = _Slot(s, self.envs.qpos_action(i))
        if self.recorder is not None:
            self.recorder.start(idx, [s.rollout for s in specs])
        episodes = [self.episode(s, i) for i, s in zip(idx, specs, strict=True)]  # a bad demo stops the job
        try:
            self.policy.reset(episodes, self._env_idx(idx))
        except NotAttempted:  # nothing was attempted: the job stops, no record is written
            raise
        except Exception as exc:  # noqa: BLE001  (a crashed policy is a recorded failure)
            for i in idx:
                self._done.append(self._end(slots, i, "policy_error", error_text(exc)))

    def _ask(self, slots, _pending, need: list[int] | None = None) -> None:
        """Ask the policy for the sub-envs whose queue ran dry (`need`, when the caller knows them)."""
        if need is None:
            need = [i for i, s in enumerate(slots) if s is not None and not s.left]
            if not need:
                return
        t0 = time.perf_counter()
        obs = self._observe(slots, need)
        if obs is None:
            return
        try:
            chunks = split_chunks(self.policy.act(obs, self._env_idx(need)), len(need))
        except NotAttempted:
            raise
        except Exception as exc:  # noqa: BLE001
            self._done.extend(self._end(slots, i, "policy_error", error_text(exc)) for i in need)
            return
        dt = time.perf_counter() - t0
        for i, chunk in zip(need, chunks, strict=True):
            slot = slots[i]
            slot.calls, slot.latency = slot.calls + 1, slot.latency + dt
            if isinstance(chunk, BaseException):
                if isinstance(chunk, NotAttempted):
                    raise chunk
                self._done.append(self._end(slots, i, "policy_error", error_text(chunk)))
                continue
            raw = chunk.tobytes()  # a copy: the policy may reuse its array for the next chunk
            problem = chunk_problem(chunk, raw)
            if problem:
                self._done.append(self._end(slots, i, "policy_error", f"ValueError: {problem}"))
            else:
                slot.sent += raw
                # Beside other sub-envs, the policy is called again before these rows are all executed,
                # and may write its next answer over them: they are executed from a copy then.
                slot.rows, slot.left = iter(chunk.copy() if len(slots) > 1 else chunk), len(chunk)

    def _observe(self, slots, idx: list[int]) -> dict | None:
        """What the policy reads of sub-envs `idx` now, or None when reading it failed (an env_error each)."""
        if not self.wants:
            return {}  # a blind policy: nothing to read
        prev = np.stack([slots[i].prev for i in idx]) if self._proprio else None
        try:
            return self.envs.observe(idx, self.wants, prev)
        except Exception as exc:  # noqa: BLE001
            self._done.extend(self._end(slots, i, "env_error", error_text(exc)) for i in idx)
            return None

    def _look(self, slots, idx: list[int]) -> None:
        """Hand a policy reading a history the observation of sub-envs `idx` between two decisions."""
        obs = self._observe(slots, idx)
        if obs is None:
            return
        try:
            self.policy.observe(obs, self._env_idx(idx))
        except NotAttempted:
            raise
        except Exception as exc:  # noqa: BLE001
            self._done.extend(self._end(slots, i, "policy_error", error_text(exc)) for i in idx)

    def _env_idx(self, idx: list[int]) -> np.ndarray:
        """`idx` as the policy's `env_idx` array: made once a subset, read-only (shared between calls)."""
        key = tuple(idx)
        arr = self._index.get(key)
        if arr is None:
            if len(self._index) > 256:  # many sub-envs finishing apart: subsets do not repeat much
                self._index.clear()
            arr = self._index[key] = np.asarray(idx)
            arr.flags.writeable = False
        return arr

    def _step(self, slots, _pending) -> None:
        step = {i: s.pop() for i, s in enumerate(slots) if s is not None}
        if not step:
            return
        results = self.envs.step(step)
        if self.recorder is not None:
            self.recorder.capture([i for i in step if not isinstance(results[i], BaseException)])
        for i, action in step.items():
            self._stepped(slots, i, action, results[i])
        if self.history > 1:
            look = [i for i in step if slots[i] is not None and 0 < slots[i].left < self.history]
            if look:
                self._look(slots, look)

    def _stepped(self, slots, i: int, action: np.ndarray, res) -> None:
        """Book sub-env i's step with `action`: res is (success, terminated, truncated) or what it raised."""
        if isinstance(res, BaseException):
            self._done.append(self._end(slots, i, "env_error", error_text(res)))
            return
        slot = slots[i]
        success, terminated, truncated = res
        if self._proprio:
            slot.prev = action.copy()
        out = slot.out
        out.steps += 1
        out.success_once |= success
        if (terminated and self.stop_on_success) or truncated:
            self._done.append(self._end(slots, i, None, None))

    def _end(self, slots, i: int, reason: str | None, error: str | None) -> tuple[RolloutSpec, Outcome]:
        slot = slots[i]
        out = slot.out
        out.failure_reason, out.error = reason, error
        out.success = reason is None and self.envs.final_success(i)
        if reason is None and not out.success:
            out.failure_reason = "timeout"
        out.progress = self._safe(lambda: self.envs.progress(i), {})
        shown = self.shown_task(slot.spec) if self.shown_task is not None and reason is None else None
        if shown is not None:  # an errored rollout's final state is no result of the policy's
            out.shown_task_success = self._safe(lambda: self.envs.shown_task_success(i, shown), None)
        out.final_state_sha256 = self._safe(lambda: self.envs.final_state_sha256(i), None)
        out.action_sha256 = hashlib.sha256(memoryview(slot.sent)[: out.steps * _ROW]).hexdigest()  # the rows executed
        out.latency_ms = round(1e3 * slot.latency / slot.calls, 3) if slot.calls else None
        out.policy_info = self._safe(lambda: dict(self.policy.episode_info(np.asarray([i]))[0]), {})
        out.seconds = round(time.perf_counter() - slot.t0, 4)
        if self.recorder is not None:
            self.recorder.finish(i)
        slots[i] = None
        return slot.spec, out

    @staticmethod
    def _safe(fn, default):
        try:
            return fn()
        except Exception:  # noqa: BLE001  (a broken env or policy must not lose the record)
            return default
