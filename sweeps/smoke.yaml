# @package _global_
# A minute-long plumbing check: one task, one run, two rollouts, oracle and random.
# python run.py -m +sweep=smoke
defaults:
  - override /suite: ND
eval:
  rollouts: 2
  runs: 1
results_dir: runs/smoke
hydra:
  sweeper:
    params:
      task: pick_cube
      eval.run: "0"
      policy: oracle,random
