# @package _global_
# ND: trained on clean videos + clean robot data; evaluated in the clean env with clean videos.
suite:
  name: ND
  description: no distraction
  distract: false
  demo_condition: ND
  train_condition: ND
hydra:
  sweeper:
    params:
      task: ${benchmark_tasks}
      eval.run: 0,1,2
