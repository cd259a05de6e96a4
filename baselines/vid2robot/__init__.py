"""Vid2Robot (Jain et al. 2024): a video-conditioned policy, trained here end to end.

`model.Vid2RobotNet` is the network, `learner.Vid2RobotLearner` what `train.py` trains it
with, `policy.Vid2RobotPolicy` what `run.py` evaluates. Presets: `conf/policy/vid2robot.yaml`
(the paper's size), `vid2robot_cpu.yaml` (the learning check), `vid2robot_tiny.yaml` (tests).
"""
