# @package _global_
# WD: trained on distracted videos + distracted robot data; evaluated distracted, distracted videos.
suite:
  name: WD
  description: with distraction
  distract: true
  demo_condition: WD
  train_condition: WD
hydra:
  sweeper:
    params:
      task: ${benchmark_tasks}
      eval.run: 0,1,2
