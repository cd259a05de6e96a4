"""EvaluationBank: oracle-filtered starting states, shipped as package data.

An entry is a seed, the settled `state_dict` (every actor and articulation: poses,
joint positions, velocities) and, with distractors, their identities. Evaluation
restores entries instead of re-seeding, so every policy sees numerically identical
starts: the scene is rebuilt (reset with reconfigure) and then the state is set, which
was measured to be exact, whereas a plain `set_state_dict` after `reset` is not.

Format: `data/<task>-<clean|distract>.npz` (one float32 array per state key, a row per
entry, NaN rows for actors an entry lacks) and `data/manifest.json` (counts, versions,
sha256). Loading checks the hash and the env version.

Each entry also has its own digest (`entry_sha256`): growing a bank appends entries and
changes the file's hash, but not the digests of the entries already in it, so records
made on entries 0-59 stay valid when the bank grows from 100 to 300.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from roboreel.tasks.distractors import DISTRACTOR_VERSION

DATA_DIR = Path(__file__).parent / "data"
MANIFEST = "manifest.json"
PAPER_ROLLOUTS = 20  # the protocol's rollouts per run: the stride between runs' slices


class BankError(RuntimeError):
    """A bank is missing, stale, corrupted, or too small for what was asked."""


def bank_key(task: str, distract: bool) -> str:
    return f"{task}-{'distract' if distract else 'clean'}"


def build_command(task: str, distract: bool, size: int = 300) -> str:
    return f"python -m roboreel.banks build task={task} distract={str(distract).lower()} size={size}"


@dataclass
class BankEntry:
    """One starting state."""

    index: int
    seed: int
    state: dict
    distractor_names: list[str]

    def state_dict(self) -> dict:
        """The state as ManiSkill's nested dict of (1, D) torch tensors."""
        out: dict = {}
        for key, row in self.state.items():
            group, name = key.split("/", 1)
            out.setdefault(group, {})[name] = torch.from_numpy(row[None].copy())
        return out


def sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def read_manifest(data_dir: Path = DATA_DIR) -> dict:
    path = Path(data_dir) / MANIFEST
    return json.loads(path.read_text()) if path.exists() else {}


class EvaluationBank:
    """The bank of one (task, distract) pair.

    Args:
        task: task id.
        distract: the distracted bank (True) or the clean one.
        data_dir: folder holding the npz files and the manifest (package data by default).
        verify: check the sha256 and the env version against the task's constant.
    """

    def __init__(self, task: str, distract: bool, data_dir: str | Path | None = None, verify: bool = True):
        self.task, self.distract = task, bool(distract)
        self.data_dir = Path(data_dir) if data_dir else DATA_DIR
        self.key = bank_key(task, distract)
        meta = read_manifest(self.data_dir).get(self.key)
        self.path = self.data_dir / f"{self.key}.npz"
        if meta is None or not self.path.exists():
            raise BankError(f"no evaluation bank for {self.key} in {self.data_dir}; "
                            f"build it with: {build_command(task, distract)}")
        self.meta = meta
        if verify:
            self._verify()
        self._arrays = dict(np.load(self.path, allow_pickle=False))

    def _verify(self) -> None:
        from roboreel.tasks import TASKS

        digest = sha256(self.path)
        if digest != self.meta["sha256"]:
            raise BankError(f"bank {self.path} does not match its manifest hash (corrupted or edited); "
                            f"restore it from git or rebuild: {build_command(self.task, self.distract)}")
        version = TASKS.get(self.task).ENV_VERSION
        if self.meta["env_version"] != version:
            raise BankError(f"bank {self.key} was made for env version {self.meta['env_version']}, the task is at "
                            f"version {version}; rebuild it with: {build_command(self.task, self.distract)} fresh=true")
        if self.distract and bank_distractor_version(self.meta) != DISTRACTOR_VERSION:
            raise BankError(f"bank {self.key} was made with distractor placement version "
                            f"{bank_distractor_version(self.meta)}, the code is at {DISTRACTOR_VERSION}; rebuild it "
                            f"with: {build_command(self.task, self.distract)} fresh=true")

    @property
    def sha256(self) -> str:
        return self.meta["sha256"]

    def __len__(self) -> int:
        return int(self._arrays["seeds"].shape[0])

    def entry_sha256(self, index: int) -> str:
        """Digest of entry `index` (seed, distractors, every state row) and the versions it was made under."""
        self.entry(index)  # out of range is the same clear error
        h = hashlib.sha256(json.dumps(dict(task=self.task, distract=self.distract, env=self.meta["env_version"],
                                           placement=bank_distractor_version(self.meta) if self.distract else None,
                                           seed=int(self._arrays["seeds"][index]),
                                           distractors=str(self._arrays["distractors"][index]))).encode())
        for key in sorted(k for k in self._arrays if k.startswith("state:")):
            h.update(key.encode())
            h.update(np.ascontiguousarray(self._arrays[key][index], dtype=np.float32).tobytes())
        return h.hexdigest()

    def started_record(self, record) -> bool:
        """Whether an evaluation record (a `RolloutRecord`) started from this bank's entry as it is now (by entry digest)."""
        i, versions = record.bank_entry, record.versions or {}
        return isinstance(i, int) and 0 <= i < len(self) and versions.get("bank_entry_sha256") == self.entry_sha256(i)

    def entry(self, index: int) -> BankEntry:
        """Entry `index`; asking beyond the bank is a clear error."""
        if not 0 <= index < len(self):
            raise BankError(f"bank {self.key} holds {len(self)} entries; entry {index} was asked for. "
                            f"Grow it with: {build_command(self.task, self.distract, size=index + 1)}")
        state = {k[6:]: v[index] for k, v in self._arrays.items() if k.startswith("state:") and not np.isnan(v[index]).any()}
        names = str(self._arrays["distractors"][index])
        return BankEntry(index, int(self._arrays["seeds"][index]), state, names.split(",") if names else [])


def bank_distractor_version(meta: dict) -> int:
    """The distractor placement version a distracted bank was built under (1 before it was recorded)."""
    return int(meta.get("distractor_version", 1))


def entry_index(run: int, rollout: int, rollouts: int = PAPER_ROLLOUTS, runs: int = 3,
                bank_size: int | None = None) -> int:
    """The bank entry of rollout `rollout` of run `run` (SPEC section 4), owned by that pair alone.

    The first 20 rollouts of run k use entries 20k .. 20k+19 from the bottom of the bank,
    so a short run is a prefix of the full one and runs 0-2 use the paper's entries 0-59
    (run 3 takes 60-79). Rollouts beyond 20 take entries from the top downward (run 0's
    21st is entry size-1, then size-2, ...; run k's follow run k-1's). Where the two
    regions would meet it is a clear error naming the bank size needed.
    """
    if rollout < PAPER_ROLLOUTS:
        return run * PAPER_ROLLOUTS + rollout
    if bank_size is None:
        raise BankError("rollouts beyond 20 take entries from the top of the bank: its size is needed")
    extra, n_runs = rollouts - PAPER_ROLLOUTS, max(runs, run + 1)
    needed = n_runs * (PAPER_ROLLOUTS + extra)
    if needed > bank_size:
        raise BankError(f"{n_runs} runs of {rollouts} rollouts need a bank of at least {needed} entries "
                        f"(20 per run from the bottom, {extra} per run from the top); this one holds {bank_size}. "
                        "Grow it with python -m roboreel.banks build, or run fewer rollouts")
    return bank_size - 1 - (run * extra + rollout - PAPER_ROLLOUTS)


def restore(env, entry: BankEntry):
    """Rebuild the scene and set the entry's state exactly; returns reset's (obs, info)."""
    options = dict(reconfigure=True, reset_to_env_states=dict(env_states=entry.state_dict()))
    if entry.distractor_names:
        options["distractor_names"] = entry.distractor_names
    return env.reset(seed=entry.seed, options=options)
