"""RoboReel's entry point: compose the config, then `roboreel.run(cfg)`.

    python run.py -m suite=ND policy=oracle task=pick_cube    # one cell: 3 runs, then the ND table
    python run.py suite=ND policy=oracle eval.run=1            # one run, one job
"""

import os

os.environ.setdefault("HF_HUB_OFFLINE", "1")  # nothing is downloaded: weights come from policy.pretrained

import hydra  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

import roboreel  # noqa: E402
from roboreel.config import register_configs  # noqa: E402
from roboreel.entry import hydra_entry  # noqa: E402

register_configs()


@hydra.main(version_base="1.3", config_path="conf", config_name="config")
def main(cfg: DictConfig) -> float:
    return roboreel.run(cfg)


if __name__ == "__main__":
    hydra_entry(main)  # an expected error prints its message alone; a bug keeps its traceback
