# Vid2Robot at test size: trains 200 steps in seconds on one core (CI's train / resume / eval test).
defaults:
  - vid2robot
  - _self_
name: vid2robot_tiny
display_name: Vid2Robot (tiny preset)
preset: tiny
net:
  image_size: 32
  patch_size: 8
  vit_layers: 1
  vit_heads: 2
  vit_width: 32
  vit_mlp: 64
  resampler_layers: 1
  num_latents: 4
  resampler_heads: 2
  resampler_dim_head: 16
  model_dim: 32
  encoder_layers: 1
  decoder_layers: 1
  heads: 2
  prompt_frames: 2
  state_frames: 1
  embed_dim: 16
  grad_checkpointing: false
learner:
  warmup_steps: 20
  aux_batch: 4
train:
  steps: 200
  batch_size: 8
