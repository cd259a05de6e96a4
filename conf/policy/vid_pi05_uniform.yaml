# Video-conditioned pi0.5, uniform frames (the paper's strongest implicit row): 32 front-view
# demo frames drawn uniformly over the video, the prompt fixed to "complete the task".
# backend=openpi evaluates a checkpoint served by openpi (scripts/serve_policy.py on a GPU
# host): python run.py -m suite=ND policy=vid_pi05_uniform policy.server.uri=ws://HOST:8000
# backend=torch (pi0.5 in process, trained by train.py) is not built yet.
name: vid_pi05_uniform
display_name: Vid. Cond. $\pi_{0.5}$~\cite{pi05} (Uniform)
family: implicit
order: 2
tasks: null
backend: openpi
server:
  uri: ${oc.env:OPENPI_URI,ws://localhost:8000}
  api_key: null
  connect_timeout_s: 10
  timeout_s: 30               # per answer; a slower server is a recorded policy_error, never a hang
model:
  _target_: baselines.pi05.make_policy
  backend: ${policy.backend}
  name: ${policy.name}
  uri: ${policy.server.uri}
  api_key: ${policy.server.api_key}
  connect_timeout_s: ${policy.server.connect_timeout_s}
  timeout_s: ${policy.server.timeout_s}
  image_size: [224, 224]
  state: [qpos]               # the 7 arm + 2 finger joint positions
  execute_steps: null         # run the whole returned chunk before asking again
  obs_keys:                   # what the paper's policy reads; null drops a key
    images: {observation/image: front, observation/wrist_image: hand}
    state: observation/state
    prompt: prompt
    demo_frames: observation/demo_frames       # (32, 224, 224, 3) uint8
    demo_frame_ids: observation/demo_frame_ids  # (32,) absolute frame numbers (temporal position)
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
