"""pi0.5's discrete state input: the normalised state written into the prompt.

pi0.5 has no state projection: each state dimension, normalised to [-1, 1], is cut into 256
equal bins and its bin number written as text after the task, in openpi's format
``"Task: <task>, State: <b_1> <b_2> ...;\\nAction: "`` (the task with underscores and newlines
turned into spaces). Values outside [-1, 1] fall into the end bins.
"""

from __future__ import annotations

import numpy as np

BINS = 256


def discretise_state(state: np.ndarray, bins: int = BINS) -> np.ndarray:
    """(..., D) state in [-1, 1] -> (..., D) bin numbers in [0, bins - 1]."""
    edges = np.linspace(-1.0, 1.0, bins + 1)[:-1]
    return np.clip(np.digitize(np.asarray(state, dtype=np.float64), edges) - 1, 0, bins - 1)


def state_prompt(task: str, state: np.ndarray, bins: int = BINS) -> str:
    """The prompt text of one sample: the task and its discretised (D,) state."""
    cleaned = task.strip().replace("_", " ").replace("\n", " ")
    return f"Task: {cleaned}, State: {' '.join(map(str, discretise_state(state, bins).tolist()))};\nAction: "
