"""Train a learned baseline on a suite's training set: compose the config, then `roboreel.training.loop.train`.

    python train.py policy=vid2robot suite=ND                        # the paper's size: a GPU job
    python train.py policy=vid2robot_cpu suite=ND train.tasks=[pick_cube] logger=none
"""

import os

os.environ.setdefault("HF_HUB_OFFLINE", "1")  # nothing is downloaded: weights come from policy.pretrained

import hydra  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

from roboreel.config import register_configs  # noqa: E402
from roboreel.entry import hydra_entry  # noqa: E402

register_configs()


@hydra.main(version_base="1.3", config_path="conf", config_name="train")
def main(cfg: DictConfig) -> None:
    from roboreel.training.loop import train

    train(cfg)


if __name__ == "__main__":
    hydra_entry(main)  # an expected error prints its message alone; a bug keeps its traceback
