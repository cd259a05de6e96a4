"""LeRobot's own policies as rows: a checkpoint `lerobot-train` wrote on a RoboReel export, evaluated by
`run.py policy=lerobot policy.pretrained=<pretrained_model folder>` (`baselines.lerobot.policy`)."""
