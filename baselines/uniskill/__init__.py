"""UniSkill (Kim et al. 2025): a skill encoder over two-frame windows and LeRobot's
DiffusionPolicy conditioned on the skill. `isd` the encoder and its stand-in trainer,
`model` the networks, `learner` what train.py drives, `policy` what run.py drives."""
