# Vid2Robot small enough to train on two CPU cores in under an hour: the learning check
# (python train.py policy=vid2robot_cpu suite=ND train.tasks=[pick_cube]).
defaults:
  - vid2robot
  - _self_
name: vid2robot_cpu
display_name: Vid2Robot (cpu preset)
preset: cpu
net:
  image_size: 64
  patch_size: 8
  vit_layers: 3
  vit_heads: 3
  vit_width: 192
  vit_mlp: 384
  resampler_layers: 1
  num_latents: 16
  resampler_heads: 3
  resampler_dim_head: 64
  model_dim: 192
  encoder_layers: 2
  decoder_layers: 2
  heads: 4
  prompt_frames: 4
  state_frames: 2
  embed_dim: 64
  grad_checkpointing: false
learner:
  warmup_steps: 500
  augment_shift: 4
  aux_batch: 16
train:
  steps: 15000
  batch_size: 64
