# @package _global_
# The WD table's rows with their tiny presets and 2 rollouts a run (a smoke table, captioned
# so): plumbing over every task and row on a CPU, not skill. Into runs/tiny/WD/ (scripts/tiny_table.sh: into the committed results/tiny/).
#   python run.py -m +sweep=WD_tiny hydra/launcher=submitit_local
defaults:
  - WD
  - _self_
sweep:
  name: WD_tiny
  rows: [seedo, vlm_pi05_tiny, vid_pi05_uniform_tiny, vid_pi05_keyframes_tiny, vid2robot_tiny, uniskill_tiny]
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
