# @package _global_
# PD: trained on keypoint tracks of all 100 PD videos; evaluated without video, in a clean
# and a distracted env (two settings, labelled PD-clean and PD-distract, one table).
suite:
  name: PD
  description: pose defined
  demo_condition: null
  train_condition: PD
  train_source: keypoints
  setting: clean
  settings: {clean: false, distract: true}
hydra:
  sweeper:
    params:
      task: ${benchmark_tasks}
      eval.run: 0,1,2
      suite.setting: clean,distract
