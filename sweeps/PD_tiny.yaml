# @package _global_
# The PD table with PointPolicy's tiny preset and 2 rollouts a run (a smoke table, captioned
# so), into runs/tiny/PD/ (scripts/tiny_table.sh: into the committed results/tiny/).
#   python run.py -m +sweep=PD_tiny hydra/launcher=submitit_local
defaults:
  - PD
  - _self_
sweep:
  name: PD_tiny
  rows: [point_policy_tiny]
eval:
  rollouts: 2
results_dir: runs/tiny
# Its own data and checkpoints (scripts/tiny_table.sh fills them), and 64x64 cameras throughout
# (data, training, evaluation, the demos), so a row of every task fits in minutes on two cores.
# Named here, not left to the checkpoints: the rows without one (SeeDo, the references) need it too.
data:
  root: ~/.cache/roboreel/tiny
checkpoints_dir: checkpoints/tiny
env:
  camera_width: 64
  camera_height: 64
demos:
  synth: {width: 64, height: 64, cameras: [front]}
hydra:
  sweeper:
    max_batch_size: 2   # two jobs at a time (two cores): submitit_local would start every job at once
