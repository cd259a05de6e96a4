# @package _global_
# The paper's ND table (tab:no_distraction_training_no_distraction_eval_per_task): its six
# rows in its order and families, the oracle and random as the reference group under them,
# on the ten tasks x 3 runs x 20 rollouts. Learned rows evaluate the checkpoints train.py
# wrote (python train.py -m policy=<learned rows> suite=ND); the VLM rows need an endpoint
# or a filled cache (python -m roboreel.vlm ...).
#   python run.py -m +sweep=ND                          # here, one job after another
#   python run.py -m +sweep=ND hydra/launcher=slurm     # one SLURM job per run
defaults:
  - override /suite: ND
sweep:
  name: ND
  rows: [seedo, vlm_pi05, vid_pi05_uniform, vid_pi05_keyframes, vid2robot, uniskill]
  references: [oracle, random]
  keep_going: true   # a failed job is footnoted in the table and reported at the end, not fatal to the sweep
hydra:
  sweeper:
    params:
      policy: ${roboreel.sweep_policies:${sweep.rows},${sweep.references}}
