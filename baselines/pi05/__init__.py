"""The pi0.5 family: video-conditioned (uniform, keyframes), language-conditioned (VLM, expert).

One policy config, two back ends (`policy.backend`):

* ``openpi``: a checkpoint served by openpi, spoken to through `openpi-client` (`served.py`).
* ``torch``: pi0.5 in process on LeRobot's pi0 (not built yet: `make_policy` says so).

`inputs.py` holds what both back ends show the model (demo frames, prompt, state).
"""

from __future__ import annotations

BACKENDS = ("openpi", "torch")


def make_policy(backend: str = "openpi", **kwargs):
    """The pi0.5 policy for `backend` (the `_target_` of the family's policy configs)."""
    if backend == "openpi":
        from baselines.pi05.served import ServedPi05Policy

        return ServedPi05Policy(**kwargs)
    if backend == "torch":
        raise NotImplementedError(
            "policy.backend=torch (pi0.5 in process on LeRobot's pi0, trained by train.py) is not built yet; "
            "evaluate a checkpoint served by openpi with policy.backend=openpi policy.server.uri=ws://HOST:8000")
    raise ValueError(f"unknown pi0.5 backend {backend!r}; known: {', '.join(BACKENDS)}")
