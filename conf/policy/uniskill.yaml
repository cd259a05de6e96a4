# UniSkill at the paper's size (appendix "Training Details", UniSkill): the ISD encoder gives a
# 64-d skill from a two-frame window; LeRobot's DiffusionPolicy, conditioned on it as
# observation.environment_state, acts. Two ResNet-18 + spatial-softmax encoders (front, wrist;
# 32 keypoints; random 116x116 crops), U-Net [256, 512, 1024], kernel 5, 8 groups, step
# embedding 256, DDPM-style training with 100 timesteps sampled by DDIM in 10 steps,
# squaredcos_cap_v2, clip_sample; horizons 2 / 8 / 16; EMA power 0.75; Adam 1e-4, no weight
# decay, batch 256, 100k steps, seed 0; skill_aug with aug_num=5.
# A GPU job: python train.py policy=uniskill suite=ND
name: uniskill
display_name: UniSkill
family: implicit
order: 5
tasks: null
preset: null
checkpoint: ${checkpoints_dir}/${policy.name}/${suite.train_condition}${roboreel.seed_dir:${oc.select:train_seed,0}}/last.pt
# The paper loads the released ISD encoder and freezes it. A local state dict of *this*
# encoder (baselines/uniskill/isd.py; the released weights need converting to its names):
# loaded and frozen. null: the encoder is trained here by the forward-dynamics stand-in,
# which the records and the table footnote say.
pretrained: null
allow_visual_mismatch: false
cameras: [front, hand]
net:
  image_size: 128
  skill_gap: 8               # k: robot steps between a skill window's two frames
  isd:
    image_size: 128
    patch_size: 16
    width: 384
    layers: 6
    heads: 6
    skill_dim: 64
    use_depth: true          # RGB-D windows: collect the robot data with depth=true
  diffusion:
    n_obs_steps: 2
    horizon: 16
    n_action_steps: 8
    drop_n_last_frames: 7
    vision_backbone: resnet18
    pretrained_backbone_weights: null   # torchvision weights would be downloaded: random init
    crop_shape: [116, 116]
    crop_is_random: true
    use_group_norm: true
    spatial_softmax_num_keypoints: 32
    use_separate_rgb_encoder_per_camera: true
    down_dims: [256, 512, 1024]
    kernel_size: 5
    n_groups: 8
    diffusion_step_embed_dim: 256
    use_film_scale_modulation: true
    noise_scheduler_type: DDIM
    num_train_timesteps: 100
    num_inference_steps: 10
    beta_schedule: squaredcos_cap_v2
    clip_sample: true
    clip_sample_range: 1.0
    prediction_type: epsilon
learner:
  _target_: baselines.uniskill.learner.UniSkillLearner
  isd: ${policy.net.isd}
  diffusion: ${policy.net.diffusion}
  cameras: ${policy.cameras}
  image_size: ${policy.net.image_size}
  skill_gap: ${policy.net.skill_gap}
  skill_aug: true
  aug_num: 5
  lr: 1.0e-4
  warmup_steps: 500
  fdm_weight: 1.0
  fdm_size: 32
  pretrained: ${policy.pretrained}
train:
  steps: 100000
  batch_size: 256
model:
  _target_: baselines.uniskill.policy.UniSkillPolicy
  checkpoint: ${policy.checkpoint}
  name: ${policy.name}
  condition: ${suite.train_condition}
  allow_visual_mismatch: ${policy.allow_visual_mismatch}
