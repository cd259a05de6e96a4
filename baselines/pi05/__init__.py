"""The pi0.5 family: video-conditioned (uniform, keyframes), language-conditioned (VLM, expert).

One policy config, two back ends (`policy.backend`):

* ``torch``: pi0.5 in process on LeRobot's pi0 (`model.py`, `net.py`), trained by `train.py`
  (`learner.py`) and evaluated by `policy.py`;
* ``openpi``: a checkpoint served by openpi, spoken to through `openpi-client` (`served.py`).

`inputs.py` holds what both back ends show the model (demo frames, prompt, state).
"""

from __future__ import annotations

BACKENDS = ("torch", "openpi")
SERVED_ONLY = ("uri", "api_key_env", "connect_timeout_s", "timeout_s", "obs_keys", "image_size", "state")
TORCH_ONLY = ("checkpoint", "condition", "allow_visual_mismatch")


def make_policy(backend: str = "torch", **kwargs):
    """The pi0.5 policy for `backend` (the `_target_` of the family's policy configs)."""
    if backend == "openpi":
        from baselines.pi05.served import ServedPi05Policy

        return ServedPi05Policy(**{k: v for k, v in kwargs.items() if k not in TORCH_ONLY})
    if backend == "torch":
        from baselines.pi05.policy import Pi05Policy

        return Pi05Policy(**{k: v for k, v in kwargs.items() if k not in SERVED_ONLY})
    raise ValueError(f"unknown pi0.5 backend {backend!r}; known: {', '.join(BACKENDS)}")


def _watches(model) -> bool:
    from baselines.pi05.inputs import watches

    return watches(model)


def _preflight(model) -> None:
    if model.get("backend", "torch") == "torch":  # a served checkpoint lives on its server
        from baselines.pi05.policy import Pi05Policy

        Pi05Policy.preflight(model)


make_policy.watches = _watches  # told from the config, before the model is loaded (executors.watches_demo)
make_policy.preflight = _preflight  # a missing checkpoint, before the run renders demos (executors.preflight)
