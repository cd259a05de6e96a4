# Any LeRobot policy that lerobot-train wrote (ACT, Diffusion, ...; baselines/lerobot), evaluated from
# its pretrained_model folder, at the camera size and cameras of the RoboReel export it was trained on:
#   python run.py -m suite=ND policy=lerobot policy.pretrained=<output_dir>/checkpoints/last/pretrained_model
name: lerobot
display_name: ${roboreel.lerobot_name:${policy.pretrained}}   # the checkpoint's type: "ACT (LeRobot)"
family: external          # not a paper row: its own group in the table
order: 7
tasks: null
preset: external          # trained outside this project: the records and the table say so
pretrained: null          # lerobot-train's .../checkpoints/<step>/pretrained_model
allow_visual_mismatch: false
model:
  _target_: baselines.lerobot.policy.LeRobotPolicy
  pretrained: ${policy.pretrained}
  dataset_meta: null      # the export it was trained on (policy.model.dataset_meta=); null: its train_config.json's
  device: auto
  allow_visual_mismatch: ${policy.allow_visual_mismatch}
  name: ${policy.name}
