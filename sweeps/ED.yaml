# @package _global_
# The paper's ED table (tab:no_distraction_training_with_distraction_eval_per_task): the ND
# checkpoints evaluated in the distracted env with the distracted videos; the same rows as
# ND. SeeDo trains on nothing: its ED cells are its WD records (run +sweep=WD first, into the
# same results_dir; its ED jobs say so and skip).
#   python run.py -m +sweep=ED
#   python run.py -m +sweep=ED hydra/launcher=slurm
defaults:
  - override /suite: ED
sweep:
  name: ED
  rows: [seedo, vlm_pi05, vid_pi05_uniform, vid_pi05_keyframes, vid2robot, uniskill]
  references: [oracle, random]
  keep_going: true
hydra:
  sweeper:
    params:
      policy: ${roboreel.sweep_policies:${sweep.rows},${sweep.references}}
