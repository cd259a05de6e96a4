# Video-conditioned pi0.5, uniform frames (the paper's appendix, "Model Architecture for
# Video-Conditioned pi0.5"): 32 front-view demo frames drawn uniformly, each 16 pooled tower
# tokens (512), a 3-D sinusoidal position embedding, two linear layers, prepended to pi0.5's
# prefix; prompt fixed to "complete the task". Two back ends:
#   backend=torch  (default) pi0.5 in process on LeRobot's pi0, trained by
#                  python train.py policy=vid_pi05_uniform suite=ND   (a GPU job at this size)
#   backend=openpi a checkpoint served by openpi (scripts/serve_policy.py on a GPU host):
#                  python run.py -m suite=ND policy=vid_pi05_uniform policy.backend=openpi policy.server.uri=ws://HOST:8000
name: vid_pi05_uniform
display_name: Vid. Cond. $\pi_{0.5}$~\cite{pi05} (Uniform)
family: implicit
order: 2
tasks: null
preset: null                 # the paper's size: PaliGemma 2B + So400m/14 + the 300M expert
backend: torch
checkpoint: ${checkpoints_dir}/${policy.name}/${suite.train_condition}${roboreel.seed_dir:${oc.select:train_seed,0}}/last.pt
pretrained: null             # a local folder (null: random init): PaliGemma's tokenizer + LeRobot's pi05_base
                             # model.safetensors, or openpi's pi05_base params/ (orbax; the openpi-jax extra reads it)
allow_visual_mismatch: false
cameras: [front, hand]
net:
  size:
    text: {width: 2048, layers: 18, heads: 8, kv_heads: 1, head_dim: 256, mlp: 16384, vocab: 257152}
    vision: {width: 1152, layers: 27, heads: 16, mlp: 4304, patch: 14, image: 224}
    expert: {width: 1024, mlp: 4096}
  chunk: 50                  # pi0.5's action horizon
  max_action_dim: 32
  num_steps: 10              # Euler steps of the flow at inference
  grid: 4                    # 16x16 patches pooled to 4x4: 16 tokens a frame
  pos_dim: 768
  max_tokens: 200            # the prompt with the discretised state
  train_expert_only: false   # both experts and the demo encoder fine-tuned (the paper)
  grad_checkpointing: false  # true: the Gemma MLP blocks are recomputed in the backward pass (less memory)
server:
  uri: ${oc.env:OPENPI_URI,ws://localhost:8000}
  api_key_env: OPENPI_API_KEY   # the variable holding the key (none: no key); never the key itself, which Hydra would save
  connect_timeout_s: 10
  timeout_s: 30              # per answer; a slower server is a recorded policy_error, never a hang
learner:
  _target_: baselines.pi05.learner.Pi05Learner
  net: ${policy.net}
  prompt: ${policy.model.prompt}
  demo: ${policy.model.demo}
  cameras: ${policy.cameras}
  image_size: 224
  lr: 5.0e-5
  warmup_steps: 1000
  final_lr_ratio: 0.1
  weight_decay: 1.0e-10
  pretrained: ${policy.pretrained}
train:
  steps: 50000
  batch_size: 64
model:
  _target_: baselines.pi05.make_policy
  backend: ${policy.backend}
  name: ${policy.name}
  # torch back end
  checkpoint: ${policy.checkpoint}
  condition: ${suite.train_condition}
  allow_visual_mismatch: ${policy.allow_visual_mismatch}
  # openpi back end
  uri: ${policy.server.uri}
  api_key_env: ${policy.server.api_key_env}
  connect_timeout_s: ${policy.server.connect_timeout_s}
  timeout_s: ${policy.server.timeout_s}
  image_size: [224, 224]
  state: [qpos]              # the 7 arm + 2 finger joint positions
  obs_keys:                  # what the paper's policy reads; null drops a key
    images: {observation/image: front, observation/wrist_image: hand}
    state: observation/state
    prompt: prompt
    demo_frames: observation/demo_frames       # (32, 224, 224, 3) uint8
    demo_frame_ids: observation/demo_frame_ids  # (32,) absolute frame numbers (temporal position)
  # both
  execute_steps: null        # run the whole returned chunk before asking again
  prompt:
    _target_: baselines.pi05.inputs.Prompt
    source: fixed
    text: complete the task
  demo:
    _target_: baselines.pi05.inputs.DemoFrames
    num_frames: 32
    selection: uniform
    camera: front
    size: [224, 224]
