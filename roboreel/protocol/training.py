"""What a suite trains on: the one function every training entry point uses (SPEC section 5).

| suite | human demonstrations                         | paired robot data |
|-------|----------------------------------------------|-------------------|
| ND    | ND videos, train split (ids 0-79)            | ND trajectories   |
| WD    | WD videos, train split                       | WD trajectories   |
| ED    | ND videos, train split (evaluated on WD)     | ND trajectories   |
| PD    | keypoint tracks of all 100 PD videos         | none              |
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig


@dataclass(frozen=True)
class TrainingSelection:
    """Where a suite's training data lives, and which part of it to use."""

    suite: str
    condition: str
    human_root: Path
    human_ids: tuple[int, ...]
    needs_keypoints: bool
    robot_dir: Path | None


def training_selection(suite: DictConfig, task: str, data_root: str | Path) -> TrainingSelection:
    """The training data of `suite` for `task` under `data_root` (see the module table)."""
    from roboreel.demos.layout import split_ids

    root = Path(data_root).expanduser()
    condition = suite.train_condition
    keypoints = suite.get("train_source", "videos") == "keypoints"
    ids = tuple(split_ids("all" if keypoints else "train"))
    robot = None if keypoints else root / "robot" / task / condition
    return TrainingSelection(suite.name, condition, root / "human", ids, keypoints, robot)


def open_training_demos(selection: TrainingSelection, task: str, cameras=("front",)):
    """The selected human demonstrations as a DemoDataset (checked: missing ones are listed)."""
    from roboreel.demos.dataset import DemoDataset
    from roboreel.demos.layout import check_dataset

    check_dataset(selection.human_root, task, selection.condition, selection.human_ids, cameras,
                  keypoints=selection.needs_keypoints)
    return DemoDataset(selection.human_root, task, selection.condition, split=list(selection.human_ids),
                       cameras=cameras, check=False)
