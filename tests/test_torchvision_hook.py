"""A plain `import torchvision` and LeRobot's own command line work in the project's environment."""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from roboreel.torchvision_hook import PTH_LINE, PTH_NAME

PTH = Path(sysconfig.get_paths()["purelib"]) / PTH_NAME
PROBE = """
import sys
assert "torch" not in sys.modules, "the start-up hook imported torch"   # nothing heavy at start-up
import torch, torchvision
from torchvision import transforms                                        # what LeRobot uses
print("imported", torchvision.__version__)
try:
    torchvision.ops.nms(torch.rand(3, 4), torch.rand(3), 0.5)             # needs the compiled library
except RuntimeError as e:
    print("nms:", str(e).splitlines()[0])
"""


def _python(code: str, tmp_path: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # as a user's shell has it
    return subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=300)


@pytest.mark.skipif(not PTH.is_file(), reason=f"{PTH} is written by make setup (python -m roboreel.torchvision_hook)")
def test_a_plain_import_works_and_an_op_that_needs_the_library_is_a_clear_error(tmp_path):
    assert PTH.read_text() == PTH_LINE
    done = _python(PROBE, tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "imported" in done.stdout
    lines = [x for x in done.stdout.splitlines() if x.startswith("nms:")]
    # where torchvision's library loads (a matching build), nms runs and prints nothing
    assert not lines or "Couldn't load custom C++ ops" in lines[0]


@pytest.mark.skipif(not PTH.is_file(), reason=f"{PTH} is written by make setup")
def test_the_projects_own_preparation_first_does_not_prepare_twice(tmp_path):
    """The project's imports call prepare_torchvision before any torchvision import: its find_spec must
    not run the start-up hook, which would define the stubs a second time (a TORCH_LIBRARY error)."""
    code = "from roboreel.torchvision_hook import prepare_torchvision\nprepare_torchvision()\n" + PROBE.split("\n", 3)[3]
    done = _python(code, tmp_path)
    assert done.returncode == 0 and "imported" in done.stdout, done.stderr[-2000:]


@pytest.mark.skipif(not PTH.is_file(), reason=f"{PTH} is written by make setup")
def test_lerobot_train_starts(tmp_path):
    exe = Path(sys.executable).with_name("lerobot-train")
    if not exe.is_file():
        pytest.skip("the lerobot extra is not installed")
    done = subprocess.run([str(exe), "--help"], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"})
    assert done.returncode == 0 and "--policy.type" in done.stdout, done.stderr[-2000:]


def test_without_the_hook_the_import_fails_as_the_issue_measured(tmp_path):
    """The control: the same interpreter with site-packages' .pth files skipped (-S would drop them
    all; instead the hook is removed before the import), so the hook is what makes it work."""
    code = ("import roboreel.torchvision_hook as h; h.uninstall(); import torchvision")
    done = _python(code, tmp_path)
    if done.returncode == 0:
        pytest.skip("torchvision's compiled library loads here: nothing to prepare")
    assert "torchvision::nms does not exist" in done.stderr
