"""The evaluation demonstrations of a run: opened and read for every rollout.

A suite names the demo condition shown at evaluation (ND, WD; none for PD). The
evaluation split (ids 80-99) is read from `data.root`; when demos are missing and
`data.generate_missing` is true, the stand-in generator renders them first (small
resolution, cached under `data.root`), so every suite runs end to end on a fresh machine.
"""

from __future__ import annotations

import logging
from pathlib import Path

from hydra.utils import to_absolute_path

from roboreel.demos.layout import DemoDataError, check_dataset, split_ids

log = logging.getLogger("roboreel")


class EvalDemos:
    """Opens evaluation demo `demo_id` of one task and condition, reading its frames."""

    def __init__(self, root: Path, task: str, condition: str, cameras=("front",)):
        from roboreel.demos.dataset import DemoDataset

        self.dataset = DemoDataset(root, task, condition, split="eval", cameras=cameras)

    def open(self, demo_id: int):
        """The demo, after reading its frames once (a demo that cannot be read fails here)."""
        demo = self.dataset[demo_id]
        demo.frames(self.dataset.cameras[0], [0, demo.num_frames - 1])
        return demo


def eval_demos(task: str, condition: str | None, root: str, generate_missing: bool = True,
               cameras=("front",), synth: dict | None = None) -> EvalDemos | None:
    """The `_target_` of `conf/demos`: None when the suite shows no demo (PD)."""
    if condition is None:
        return None
    root_path = Path(to_absolute_path(str(root))).expanduser()
    ids = split_ids("eval")
    try:
        check_dataset(root_path, task, condition, ids, cameras)
    except DemoDataError:
        if not generate_missing:
            raise
        from roboreel.demos.synth import synthesize

        log.info("generating stand-in evaluation demos for %s/%s under %s", task, condition, root_path)
        synthesize(root_path, task, condition, ids, **(synth or {}))
    return EvalDemos(root_path, task, condition, cameras)
