# PointPolicy at test size: trains on a few stand-in tracks in about a minute on one core (the
# overfit check: python train.py policy=point_policy_tiny suite=PD 'train.tasks=[push_cube]'
# train.demo_ids=[0,...,9], then evaluated from those demos' own start states).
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
  steps: 1500
  batch_size: 64
