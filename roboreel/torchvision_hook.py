"""Make a plain ``import torchvision`` work in this project's environment, in any process.

torchvision's only PyPI build for our CPU torch is a CUDA one, whose ops library does not load
beside it (`roboreel.collect.lerobot_compat` says why and what `prepare_torchvision` does). The
project's own imports go through that function; LeRobot's command line (`lerobot-train`) and a
user's ``python -c "import torchvision"`` do not. `make setup` therefore installs
``roboreel-torchvision.pth`` into the environment's site-packages, which runs `install()` at
interpreter start-up: a finder on `sys.meta_path` that, the first time anything imports
torchvision, runs `prepare_torchvision` and steps aside. Nothing else is imported at start-up
(torch is imported only when torchvision is), and where torchvision's library loads, nothing changes.
"""

from __future__ import annotations

import sys

PTH_NAME = "roboreel-torchvision.pth"
PTH_LINE = "import roboreel.torchvision_hook; roboreel.torchvision_hook.install()\n"


class _PrepareTorchvision:
    """A meta-path finder that finds nothing: it prepares torchvision's ops, then lets the real finders load it."""

    def find_spec(self, name, path=None, target=None):
        if name == "torchvision":
            uninstall()
            from roboreel.collect.lerobot_compat import prepare_torchvision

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
    from pathlib import Path

    path = Path(site_packages) / PTH_NAME
    path.write_text(PTH_LINE)
    return str(path)


if __name__ == "__main__":  # make setup: python -m roboreel.torchvision_hook
    import sysconfig

    print(f"[setup] {write_pth(sysconfig.get_paths()['purelib'])}: a plain `import torchvision` now works here")
