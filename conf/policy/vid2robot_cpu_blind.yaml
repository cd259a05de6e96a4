# The camera check of the learning check: vid2robot_cpu's own checkpoint, fed black robot-camera
# frames (the demo and proprio unchanged). It must score well below vid2robot_cpu.
defaults:
  - vid2robot_cpu
  - _self_
name: vid2robot_cpu_blind
display_name: Vid2Robot (cpu preset, blank cameras)
checkpoint: ${checkpoints_dir}/vid2robot_cpu/${suite.train_condition}${roboreel.seed_dir:${oc.select:train_seed,0}}/last.pt
model:
  blank_cameras: true
  name: vid2robot_cpu         # whose train.py command a missing checkpoint names
