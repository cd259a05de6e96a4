# @package _global_
# The PD suite's table (the paper's PointPolicy figure, fig:keypoint): PointPolicy, one model
# per task trained on the keypoint tracks of all 100 PD videos, in the clean and the
# distracted setting (one table, two blocks), the oracle and random under it.
#   python train.py policy=point_policy suite=PD        # one model per task
#   python run.py -m +sweep=PD
defaults:
  - override /suite: PD
sweep:
  name: PD
  rows: [point_policy]
  references: [oracle, random]
  keep_going: true
hydra:
  sweeper:
    params:
      policy: ${roboreel.sweep_policies:${sweep.rows},${sweep.references}}
