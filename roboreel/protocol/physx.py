"""Whether the gpu executor can run here: a CUDA device, a policy that needs no single env's
simulator, and SAPIEN's GPU PhysX library installed (it is downloaded at first use, which an
offline node cannot do), each refused before any record is written, with the fix.
"""

from __future__ import annotations

import platform
import zipfile
from pathlib import Path

import torch
from omegaconf import DictConfig


class GPUUnavailable(RuntimeError):
    """The gpu executor was asked for where it cannot run."""


def check_gpu(cfg: DictConfig, privileged: bool) -> None:
    """Refuse what the gpu executor cannot run, with what to use instead."""
    if privileged:
        raise GPUUnavailable(
            f"policy {cfg.policy.name} is privileged (it reads one env's simulator, as the oracle does) and runs only "
            "with eval.executor=serial or eval.executor=workers; the gpu executor hands policies observations only")
    if not torch.cuda.is_available():
        raise GPUUnavailable("eval.executor=gpu needs a CUDA device (torch.cuda.is_available() is False here); "
                             "use eval.executor=serial or eval.executor=workers eval.workers=auto on a CPU")
    enable_physx_gpu()


def enable_physx_gpu() -> None:
    """Load SAPIEN's GPU PhysX before any env is built, or say how to install it.

    SAPIEN ships without its GPU PhysX library and downloads it from GitHub at the first
    `enable_gpu()` into ~/.sapien/physx/<version>/ (measured: neither this workplace's CPU
    machines nor its GPU machines reach GitHub, and cluster compute nodes often do not):
    that failure surfaces deep inside ManiSkill's env build as a connection error, so it is
    caught here, before any record is written, and named with the file and the fix.
    """
    import sapien

    if sapien.physx.is_gpu_enabled():
        return
    version = sapien.physx.version()
    folder = Path.home() / ".sapien" / "physx" / version
    arch = "linux-aarch64-so" if platform.machine() in ("aarch64", "arm64") else "linux-so"
    url = f"https://github.com/sapien-sim/physx-precompiled/releases/download/{version}/{arch}.zip"
    lib = folder / "libPhysXGpu_64.so"
    try:
        sapien.physx.enable_gpu()
    except (OSError, zipfile.BadZipFile) as exc:  # requests' errors are OSErrors; so is a library that will not load
        why, instead = f"{type(exc).__name__}: {str(exc)[:200]}", "else use eval.executor=serial or eval.executor=workers"
        if lib.is_file():  # fetched: loading it (or the driver) failed
            raise GPUUnavailable(
                f"eval.executor=gpu: SAPIEN could not load its GPU PhysX library {lib} ({why}). SAPIEN opens the "
                "driver as libcuda.so: where only libcuda.so.1 is installed, a libcuda.so link to it on the loader "
                f"path is needed; a torn download is fixed by deleting {folder}; {instead}") from exc
        raise GPUUnavailable(
            f"eval.executor=gpu needs SAPIEN's GPU PhysX library {lib}, which SAPIEN fetches from {url} at first use; "
            f"that failed here ({why}). On a machine with no route to GitHub (an offline compute node), download "
            f"that zip elsewhere and unzip it into {folder} (under the HOME the job runs with); {instead}") from exc
