"""The evaluation demonstrations of a run: opened and read for every rollout.

A suite names the demo condition shown at evaluation (ND, WD; none for PD). Demos are
read from `data.root`; when the ones a run needs are missing and `data.generate_missing`
is true, the stand-in generator renders exactly those first (small resolution, cached
under `data.root`), so every suite runs end to end on a fresh machine.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

from hydra.utils import to_absolute_path

from roboreel.demos.layout import DemoDataError, check_dataset

log = logging.getLogger("roboreel")


class EvalDemos:
    """The evaluation demos of one task and condition.

    Args:
        root: dataset root (`<data.root>/human`).
        task, condition: which demos.
        cameras: cameras every demo must have.
        generate_missing: render stand-ins for missing demos instead of failing.
        synth: options for the stand-in generator (resolution, cameras); a null one takes the
            generator's default (a run settles them first: `roboreel.protocol.visuals`).
    """

    def __init__(self, root: Path, task: str, condition: str, cameras: Sequence[str] = ("front",),
                 generate_missing: bool = True, synth: dict | None = None):
        self.root, self.task, self.condition = root, task, condition
        self.cameras, self.generate_missing = list(cameras), generate_missing
        self.synth = {k: v for k, v in dict(synth or {}).items() if v is not None}

    def prepare(self, ids: Sequence[int], jobs: int = 1) -> None:
        """Make sure demos `ids` exist (generating stand-ins if allowed, in `jobs` processes), or
        raise DemoDataError."""
        try:
            check_dataset(self.root, self.task, self.condition, ids, self.cameras)
        except DemoDataError:
            if not self.generate_missing:
                raise
            from roboreel.demos.synth import synthesize

            log.info("rendering stand-in demos %s/%s %s under %s", self.task, self.condition, list(ids), self.root)
            synthesize(self.root, self.task, self.condition, list(ids), **self.synth, jobs=jobs)
        from roboreel.demos.dataset import DemoDataset

        self.dataset = DemoDataset(self.root, self.task, self.condition, split=list(ids), cameras=self.cameras)

    def open(self, demo_id: int):
        """The demo, after decoding its first and last frames (an unreadable demo fails here)."""
        demo = self.dataset[demo_id]
        demo.frames(self.cameras[0], [0, demo.num_frames - 1])
        return demo


def eval_demos(task: str, condition: str | None, root: str, generate_missing: bool = True,
               cameras=("front",), synth: dict | None = None) -> EvalDemos | None:
    """The `_target_` of `conf/demos`: None when the suite shows no demo (PD)."""
    if condition is None:
        return None
    root_path = Path(to_absolute_path(str(Path(str(root)).expanduser())))  # ~ first: else it is made relative
    return EvalDemos(root_path, task, condition, cameras, generate_missing, synth)
