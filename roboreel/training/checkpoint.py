"""Training checkpoints: written atomically, loaded whole or not at all.

A checkpoint is one ``torch.save`` file holding everything a resumed run needs to take
the same next step as an uninterrupted one (weights, optimiser, scheduler, EMA, step,
the torch / numpy / python RNG states) and everything an evaluation needs to act as the
trained model did (the architecture's arguments, the normalisation statistics, the
visual signature of the training data, the resolved config, the dataset fingerprint).

It is written to a hidden temporary file in the same folder, flushed to disk and renamed
over ``last.pt``: a process killed mid-write leaves the previous checkpoint intact and a
``.tmp`` file that is never read.
"""

from __future__ import annotations

import functools
import hashlib
import os
import random
from pathlib import Path

import numpy as np
import torch

LAST = "last.pt"


class CheckpointError(FileNotFoundError):
    """A checkpoint is missing or unreadable; the message names the command that makes it."""


def rng_state(np_rng: np.random.Generator) -> dict:
    return dict(torch=torch.get_rng_state(), numpy=np_rng.bit_generator.state, python=random.getstate())


def set_rng_state(state: dict, np_rng: np.random.Generator) -> None:
    torch.set_rng_state(state["torch"])
    np_rng.bit_generator.state = state["numpy"]
    random.setstate(state["python"])


def save_atomic(payload: dict, path: str | Path) -> Path:
    """Write `payload` to `path` so that no reader ever sees a partial file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        torch.save(payload, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def require(path: str | Path, train_command: str = "") -> Path:
    """`path` if it is a file, else a `CheckpointError` naming `train_command`."""
    path = Path(path).expanduser()
    if not path.is_file():
        hint = f"; train it with `{train_command}`" if train_command else ""
        raise CheckpointError(f"no checkpoint at {path}{hint} (or point policy.checkpoint=PATH at one)")
    return path


def load(path: str | Path, train_command: str = "") -> dict:
    """The checkpoint at `path`; a missing or torn file is a `CheckpointError` naming `train_command`."""
    path = require(path, train_command)
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:  # noqa: BLE001  (a torn or foreign file: say which)
        raise CheckpointError(f"{path} is not a readable checkpoint ({type(exc).__name__}: {exc}); "
                              "delete it and train again") from exc
    if not isinstance(ckpt, dict) or "model" not in ckpt or "step" not in ckpt:
        raise CheckpointError(f"{path} is not a roboreel training checkpoint (no model / step)")
    ckpt["sha256"] = file_sha256(path)
    return ckpt


def _peek(path: str | Path) -> dict | None:
    """The checkpoint at `path` with its tensors memory-mapped, not read; None where none can be read.

    A run asks this before it builds anything (what its config leaves to the checkpoint), and a
    pi0.5 checkpoint is gigabytes. A missing or unreadable file is None here: the policy's `load`
    names what is wrong with it.
    """
    path = Path(path).expanduser()
    if not path.is_file():
        return None
    stat = path.stat()
    return _peek_file(str(path.resolve()), stat.st_mtime_ns, stat.st_size)


@functools.lru_cache(maxsize=2)
def _peek_file(path: str, mtime_ns: int, size: int) -> dict | None:
    """`_peek` of one version of a file (its time and size in the key): a run reads its signature and its
    tasks, and the file is unpickled once for both; a checkpoint written again is read again."""
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=False, mmap=True)
    except Exception:  # noqa: BLE001  (a torn or foreign file: `load` says so when the policy is built)
        return None
    return ckpt if isinstance(ckpt, dict) else None


def read_signature(path: str | Path) -> dict | None:
    """The visual signature stored in the checkpoint at `path`, or None where none can be read."""
    signature = (_peek(path) or {}).get("signature")
    return dict(signature) if isinstance(signature, dict) else None


def read_trained_tasks(path: str | Path) -> list[str] | None:
    """The tasks the checkpoint at `path` was trained on (its `tasks`), or None where it names none."""
    tasks = (_peek(path) or {}).get("tasks")
    return [str(t) for t in tasks] if isinstance(tasks, list | tuple) else None
