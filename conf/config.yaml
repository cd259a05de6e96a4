# RoboReel: one Hydra job = one evaluation run (eval.run) of one cell (task x suite x policy).
# `python run.py -m` sweeps the suite's tasks x runs (set in conf/suite/<name>.yaml) and
# aggregates the suite's table at the end.
defaults:
  - roboreel_schema
  - task: pick_cube
  - suite: ND
  - policy: oracle
  - eval: default
  - _self_

# The ten tasks every suite sweeps (a comma list: Hydra's sweep syntax); task=... narrows it.
benchmark_tasks: bowl_in_plate,close_drawer,empty_basket,open_lid,pick_cube,press_toaster,push_cube,stack_cups,toys_in_basket,toys_in_drawer

results_dir: results        # records: <results_dir>/<suite label>/<policy>/<task>/run<K>.jsonl
checkpoints_dir: checkpoints  # learned policies: <checkpoints_dir>/<policy>/<train condition>/last.pt (train.py)
overwrite: false            # true: move a run file made with another config aside (kept as .bak)

env:
  _target_: roboreel.tasks.make_env
  camera_width: 224
  camera_height: 224
  robot_visuals: auto       # auto: low-poly visuals on a CPU (fast rendering), full meshes with CUDA

bank:
  _target_: roboreel.banks.EvaluationBank
  data_dir: null            # null: the banks shipped in roboreel/banks/data
  verify: true

data:
  root: ~/.cache/roboreel/data   # the human-video dataset lives under <root>/human
  generate_missing: true         # render stand-in evaluation demos when the real ones are absent

demos:
  _target_: roboreel.protocol.demos.eval_demos
  root: ${data.root}/human
  generate_missing: ${data.generate_missing}
  cameras: [front]
  synth: {width: 128, height: 128, cameras: [egocentric, front, left, right], depth: true}

# Every VLM step goes through one client (roboreel.vlm) to any OpenAI-compatible endpoint
# (vLLM, Ollama, llama.cpp's server, a hosted API). Answers are cached per demo, so
# `python -m roboreel.vlm annotate|instruct suite=... task=...` fills the cache ahead of a sweep
# and the sweep runs without the endpoint. With no base_url and no cached answer it says so.
vlm:
  endpoint:
    base_url: ${oc.env:ROBOREEL_VLM_BASE_URL,null}   # e.g. http://localhost:8000/v1
    api_key_env: OPENAI_API_KEY                      # a local server needs none
    timeout_s: 120
    max_retries: 3                                   # on connection errors, timeouts, 429, 5xx
  cache_dir: null           # null: next to each demo (<demo>/<step>.vlm.json)
  keyframes:                # the keyframe pi0.5 variant (the paper: GPT-5.4-mini, BPP-style prompt)
    _target_: roboreel.vlm.KeyframeAnnotator
    client:
      _target_: roboreel.vlm.VLMClient
      base_url: ${vlm.endpoint.base_url}
      api_key_env: ${vlm.endpoint.api_key_env}
      timeout_s: ${vlm.endpoint.timeout_s}
      max_retries: ${vlm.endpoint.max_retries}
      model: ${oc.env:ROBOREEL_VLM_KEYFRAME_MODEL,gpt-5.4-mini}
      config_hint: vlm.keyframes.client
    camera: front
    sample_fps: 2.0
    cache_dir: ${vlm.cache_dir}
  instruct:                 # VLM + pi0.5 (the paper: Qwen3-VL-4B writes one instruction per video)
    _target_: roboreel.vlm.InstructionWriter
    client:
      _target_: roboreel.vlm.VLMClient
      base_url: ${vlm.endpoint.base_url}
      api_key_env: ${vlm.endpoint.api_key_env}
      timeout_s: ${vlm.endpoint.timeout_s}
      max_retries: ${vlm.endpoint.max_retries}
      model: ${oc.env:ROBOREEL_VLM_INSTRUCT_MODEL,Qwen/Qwen3-VL-4B-Instruct}
      config_hint: vlm.instruct.client
    camera: front
    num_frames: 8
    cache_dir: ${vlm.cache_dir}

hydra:
  job:
    chdir: false
  run:
    dir: outputs/${suite.name}/${policy.name}/${task.id}/run${eval.run}/${now:%Y%m%d-%H%M%S}
  sweep:
    dir: multirun/${now:%Y%m%d-%H%M%S}
    subdir: ${suite.name}-${policy.name}-${task.id}-run${eval.run}${oc.select:suite.setting,""}
  callbacks:
    aggregate:
      _target_: roboreel.callbacks.AggregateTables
