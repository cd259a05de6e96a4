# Vid2Robot small enough to train on two CPU cores in under an hour: the learning check
# (python train.py policy=vid2robot_cpu suite=ND train.tasks=[pick_cube]). Measured here
# (scripts/bench_train.py): a patch-8, 192-wide, 3-layer ViT at batch 64 costs ~20 s a step
# on these two cores (576 images a batch), so 15k steps would take days; this preset keeps
# the architecture and cuts the image tokens (patch 16 at 64x64: 16 a frame), the width and
# the images per batch (4 distinct prompt clips, auxiliary losses on 8 samples).
defaults:
  - vid2robot
  - _self_
name: vid2robot_cpu
display_name: Vid2Robot (cpu preset)
preset: cpu
net:
  image_size: 64
  patch_size: 16
  vit_layers: 2
  vit_heads: 2
  vit_width: 128
  vit_mlp: 256
  # A convolutional stem (net.stem, model.conv_stem) was tried: [[24, 4, 4], [48, 3, 2], [96, 3, 2]]
  # ahead of the same 16 tokens: 0 / 60 strict at 10k steps (attempt 4), 0 / 60 and 1 / 10 of its
  # own training starts at 14k steps with the holds dropped (attempt 6, results/learning_check).
  stem: null                 # the plain patchify; [[channels, kernel, stride], ...]: a convolutional stem (model.conv_stem)
  resampler_layers: 1
  num_latents: 16
  resampler_heads: 2
  resampler_dim_head: 64
  model_dim: 128
  encoder_layers: 2
  decoder_layers: 2
  heads: 4
  prompt_frames: 4
  state_frames: 2
  embed_dim: 64
  # The first learning check (absolute bins, results/learning_check) ended barely better
  # than holding still (0.018 vs 0.027 rad teacher-forced): the 256 bins of the absolute
  # range are coarse next to a step's motion. Binning action - current joints instead
  # spends them on the motion itself; the executed action is still absolute pd_joint_pos.
  relative: true
  # The proprio token reads the joints and the hand's pose only: the previous action and the
  # velocities let a cloned policy "do what it just did", which fits nearly every training step
  # and never teaches when to change course (Wen et al. 2020). ACT reads the joints only.
  # Measured (attempt 8, results/learning_check): 10 of its own training starts 0 -> 8 / 10,
  # bank entries 1 / 60 -> 5 / 60 strict (random 0 / 60) with [qpos, tcp_pos, tcp_quat]. Those
  # still let it tell its 100 training trajectories apart by the arm's path and redo the nearest
  # one (it lands beside unseen cubes): the token now reads the fingers' opening only (did the grasp
  # close), the cameras say where the cube is. The paper's Vid2Robot has no proprio token at all.
  # Measured (attempt 9): bank entries 35.0 +- 8.7 strict (21 / 60; random and blank cameras 0 / 60).
  proprio_keys: [finger_qpos]
  grad_checkpointing: false
learner:
  warmup_steps: 500
  augment_shift: 4
  aux_batch: 8
  prompts_per_task: 4
train:
  steps: 15000              # the issue's ~15k: 51.5 min at 4.86 steps/s here (attempt 9; 2 threads, 64x64 data, a VM whose host steals up to a third of its time)
  # The oracle stops ~10 steps above the cube and ~12 after closing; trained on those holds, the
  # 100-trajectory runs came to rest above every unseen cube (attempts 3 and 4): drop them
  # (training.data.without_idle: 9,563 of 11,901 steps kept). Without them no run redid more than 1 of
  # 10 of its own training starts (attempts 6, 7; attempt 3 with them: 5 / 10), bank 0-1 / 60.
  idle_tolerance: 0.003
  batch_size: 32
model:
  # The overfit check (results/learning_check) stalled 4 of 10 grasped cubes under argmax: after
  # the fingers close, training showed the same state followed by "hold" for several steps and
  # then "lift", and argmax holds forever. The mean of the arm bins moves a little and the state
  # moves on: 6 / 10 -> 8 / 10 strict from the same checkpoint.
  decoding: expectation
