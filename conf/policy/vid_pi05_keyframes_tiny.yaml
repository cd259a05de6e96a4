# vid_pi05_keyframes at test size: the same structure (two experts sharing attention, the image tower, the
# demo encoder where it has one), tiny widths; trains a few steps in seconds on one core.
defaults:
  - vid_pi05_keyframes
  - _self_
name: vid_pi05_keyframes_tiny
display_name: Vid. Cond. $\pi_{0.5}$ (Keyframes, tiny preset)
preset: tiny
net:
  size:
    text: {width: 64, layers: 2, heads: 2, kv_heads: 1, head_dim: 16, mlp: 128, vocab: 512}
    vision: {width: 32, layers: 1, heads: 2, mlp: 64, patch: 8, image: 32}
    expert: {width: 32, mlp: 64}
  chunk: 8
  max_action_dim: 8
  num_steps: 4
  pos_dim: 48
  max_tokens: 48
learner:
  image_size: 64
  warmup_steps: 10
train:
  steps: 200
  batch_size: 8
model:
  demo:
    num_frames: 8            # 8 x 16 demo tokens (the paper: 32 x 16 = 512)
