# @package _global_
# ED: trained on clean (ND) data; evaluated in the distracted env (WD banks) with WD videos 80-99.
suite:
  name: ED
  description: evaluation distraction
  distract: true
  demo_condition: WD
  train_condition: ND
hydra:
  sweeper:
    params:
      task: ${benchmark_tasks}
      eval.run: 0,1,2
