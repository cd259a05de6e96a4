# PointPolicy (the PD suite's baseline), at the public design's size: one model per task, trained
# on the task's PD keypoint tracks (python train.py policy=point_policy suite=PD
# 'train.tasks=[push_cube]' writes checkpoints/point_policy/PD/push_cube/last.pt). The hand is
# retargeted onto 9 gripper points; a point projector over a short history and a small GPT
# (4 layers, 256 wide, 2 heads) predict the next gripper waypoints and the hand's closed state; a
# rigid fit (SVD, reflections rejected and counted) gives the TCP pose, IK the joints, and a
# waypoint controller drives there in `stride` steps before the next query. AdamW, batch 128,
# 90k steps. It reads no video: its PD cells show none.
name: point_policy
display_name: PointPolicy~\cite{pointpolicy}
family: pose_defined
order: 0
tasks: null               # every task, one model each
preset: null
checkpoint: ${checkpoints_dir}/${policy.name}/${suite.train_condition}${roboreel.seed_dir:${oc.select:train_seed,0}}/${oc.select:task.id,_}/last.pt
net:
  history: 8              # frames read, `stride` apart (not stated by the paper)
  future: 8               # waypoints predicted; the first is driven to
  stride: 4               # frames (control steps) between waypoints
  width: 256
  layers: 4
  heads: 2
  dropout: 0.1
learner:
  _target_: baselines.point_policy.learner.PointPolicyLearner
  net: ${policy.net}
  lr: 1.0e-4
  weight_decay: 0.1
  warmup_steps: 1000
  gripper_weight: 0.1
train:
  steps: 90000
  batch_size: 128
model:
  _target_: baselines.point_policy.policy.TrainedPointPolicy
  checkpoint: ${policy.checkpoint}
  name: ${policy.name}
  condition: ${suite.train_condition}
