"""Make ``import torchvision`` work in this project's environment, in any process.

torchvision's only PyPI build for our CPU torch 2.13 is a CUDA one: beside the CPU torch its ops
library does not load. torchvision is written to carry on without that library, except for two
fake-kernel registrations (``nms``, ``qnms``) that fail with "operator torchvision::nms does not
exist". `prepare_torchvision` defines those two schemas first, so the rest imports (transforms
and models, which LeRobot uses); calling ``nms`` itself stays torchvision's own error. Nothing
changes where torchvision's library loads. The project's own imports call it; LeRobot's command line (`lerobot-train`) and a
user's ``python -c "import torchvision"`` do not. `make setup` therefore installs
``roboreel-torchvision.pth`` into the environment's site-packages, which runs `install()` at
interpreter start-up: a finder on `sys.meta_path` that, the first time anything imports
torchvision, runs `prepare_torchvision` and steps aside. Nothing else is imported at start-up
(torch is imported only when torchvision is), and where torchvision's library loads, nothing changes.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from pathlib import Path

PTH_NAME = "roboreel-torchvision.pth"
PTH_LINE = "import roboreel.torchvision_hook; roboreel.torchvision_hook.install()\n"
_TORCHVISION_STUBS: list = []  # the Library defining the schemas must stay alive


def _torchvision_ops_library(origin: str) -> Path | None:
    """torchvision's compiled ops library (``_C`` with this Python's extension suffix)."""
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = Path(origin).parent / f"_C{suffix}"
        if path.is_file():
            return path
    return None


def prepare_torchvision() -> None:
    """Make torchvision importable when its ops library cannot load (see the module doc).

    Idempotent; a no-op once torchvision is imported, when it is absent, or when its ops
    library loads.
    """
    uninstall()  # the start-up hook would run this again from inside the find_spec below
    if "torchvision" in sys.modules or _TORCHVISION_STUBS:
        return
    spec = importlib.util.find_spec("torchvision")
    if spec is None or spec.origin is None:
        return
    import torch

    library = _torchvision_ops_library(spec.origin)
    try:
        if library is not None:
            torch.ops.load_library(str(library))
            return
    except OSError:
        pass  # a build for another torch: fall through to the stubs
    stubs = torch.library.Library("torchvision", "DEF")
    for op in ("nms", "qnms"):
        stubs.define(f"{op}(Tensor dets, Tensor scores, float iou_threshold) -> Tensor")
    _TORCHVISION_STUBS.append(stubs)


class _PrepareTorchvision:
    """A meta-path finder that finds nothing: it prepares torchvision's ops, then lets the real finders load it."""

    def find_spec(self, name, path=None, target=None):
        if name == "torchvision":
            uninstall()
            prepare_torchvision()
        return None


def install() -> None:
    """Put the finder first on `sys.meta_path` (idempotent; a no-op once torchvision is imported)."""
    if "torchvision" not in sys.modules and not any(isinstance(f, _PrepareTorchvision) for f in sys.meta_path):
        sys.meta_path.insert(0, _PrepareTorchvision())


def uninstall() -> None:
    sys.meta_path[:] = [f for f in sys.meta_path if not isinstance(f, _PrepareTorchvision)]


def write_pth(site_packages: str) -> str:
    """Write the start-up file into `site_packages`; returns its path (`python -m roboreel.torchvision_hook`)."""
    path = Path(site_packages) / PTH_NAME
    path.write_text(PTH_LINE)
    return str(path)


if __name__ == "__main__":  # make setup: python -m roboreel.torchvision_hook
    import sysconfig

    print(f"[setup] {write_pth(sysconfig.get_paths()['purelib'])}: a plain `import torchvision` now works here")
