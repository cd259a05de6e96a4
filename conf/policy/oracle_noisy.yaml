# The oracle with 0.01 rad Gaussian noise on its joint targets: the check that the strict
# criterion is not over-strict (it may lose at most 10 points from paper to strict).
defaults:
  - oracle
  - _self_
name: oracle_noisy
display_name: Oracle (0.01 rad noise)
order: 0
model:
  action_noise: 0.01
