# UniSkill at test size: trains 200 steps in about a minute on one core (CI's train / resume /
# eval test). Same design, smaller everything. LeRobot's backbone is a torchvision ResNet, whose
# smallest is ResNet-18 (11 M parameters): its backward and Adam step are most of a tiny step,
# so the tiny preset shares one between the two cameras.
defaults:
  - uniskill
  - _self_
name: uniskill_tiny
display_name: UniSkill (tiny preset)
preset: tiny
net:
  image_size: 32
  skill_gap: 4
  isd:
    image_size: 32
    patch_size: 8
    width: 32
    layers: 1
    heads: 2
    skill_dim: 16
  diffusion:
    crop_shape: [28, 28]
    use_separate_rgb_encoder_per_camera: false
    spatial_softmax_num_keypoints: 8
    down_dims: [32, 64]
    diffusion_step_embed_dim: 32
    num_inference_steps: 4
learner:
  warmup_steps: 20
  aug_num: 2
  fdm_size: 16
train:
  steps: 200
  batch_size: 8
