# Vid2Robot at the paper's size (appendix "Training Details"): ViT-B/16 at 224, Perceiver
# resamplers (2 layers, 64 latents, 12 heads x 64), 4-layer 768-wide encoder and decoder,
# 16 prompt + 8 state frames, chunks of 4 actions, 256 bins; AdamW 3e-4, 2k warm-up, cosine
# to 1e-6, wd 0.05, batch 32, 50k steps. A GPU job: python train.py policy=vid2robot suite=ND
name: vid2robot
display_name: Vid2Robot
family: implicit
order: 4
tasks: null
preset: null                 # the paper's size
checkpoint: ${checkpoints_dir}/${policy.name}/${suite.train_condition}${roboreel.seed_dir:${oc.select:train_seed,0}}/last.pt
pretrained: null             # a local torchvision vit_b_16 state dict; null: random init (said in the records)
allow_visual_mismatch: false
cameras: [front, hand]
net:
  image_size: 224
  patch_size: 16
  vit_layers: 12
  vit_heads: 12
  vit_width: 768
  vit_mlp: 3072
  resampler_layers: 2
  num_latents: 64
  resampler_heads: 12
  resampler_dim_head: 64
  model_dim: 768
  encoder_layers: 4
  decoder_layers: 4
  heads: 8
  prompt_frames: 16
  state_frames: 8
  chunk: 4
  bins: 256
  embed_dim: 512
  use_proprio: true          # a proprio token beside the state latents (the paper's robot has no such token)
  proprio_keys: null         # the parts of the 36-d proprio the token reads (roboreel.tasks.proprio.PROPRIO_LAYOUT, PROPRIO_VIEWS); null: all
  relative: false            # bins over the data's min-max of the absolute action (the paper); true: of action - current joints
  grad_checkpointing: true
learner:
  _target_: baselines.vid2robot.learner.Vid2RobotLearner
  net: ${policy.net}
  cameras: ${policy.cameras}
  lr: 3.0e-4
  warmup_steps: 2000
  min_lr: 1.0e-6
  weight_decay: 0.05
  augment_shift: 0
  aux_batch: null
  prompts_per_task: null   # distinct prompt clips per task in a batch (null: one per sample, the paper)
  pretrained: ${policy.pretrained}
train:                       # what train.py uses for this policy (conf/train/default.yaml otherwise)
  steps: 50000
  batch_size: 32
model:
  _target_: baselines.vid2robot.policy.Vid2RobotPolicy
  checkpoint: ${policy.checkpoint}
  name: ${policy.name}
  condition: ${suite.train_condition}
  allow_visual_mismatch: ${policy.allow_visual_mismatch}
  decoding: argmax           # the paper; expectation: the arm joints at the mean of their bins
