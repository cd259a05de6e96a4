"""Shared fixtures: a quiet, unattended simulator and composed configs."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp/roboreel-xdg")
os.makedirs(os.environ["XDG_RUNTIME_DIR"], exist_ok=True)
os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")


@pytest.fixture
def compose():
    """Compose the real config (conf/config.yaml) with overrides, as `run.py` would."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from roboreel.config import register_configs

    register_configs()

    def _compose(*overrides: str, hydra_config: bool = False):
        GlobalHydra.instance().clear()
        with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
            return hydra_compose("config", overrides=list(overrides), return_hydra_config=hydra_config)

    yield _compose
    GlobalHydra.instance().clear()


def run_py(*args: str, cwd: Path = REPO, timeout: int = 600, env: dict | None = None):
    """Run `python run.py ...` in a subprocess; returns the CompletedProcess."""
    import subprocess
    import sys

    full_env = {**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}
    return subprocess.run([sys.executable, str(REPO / "run.py"), *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=full_env)
