# PointPolicy at test size: 10k steps in about 6 minutes on one core. Measured on 10 push_cube
# tracks redone from their own starts (scripts/point_policy_check.sh): 6k steps redid 7 of 10,
# 10k steps 9 of 10 (the loss still fell between them).
defaults:
  - point_policy
  - _self_
name: point_policy_tiny
display_name: PointPolicy (tiny preset)
preset: tiny
net:
  history: 2
  future: 4
  width: 64
  layers: 2
  heads: 2
  dropout: 0.0
learner:
  lr: 1.0e-3
  weight_decay: 0.0
  warmup_steps: 50
train:
  steps: 10000
  batch_size: 64
