# @package vlm
# Every VLM step goes through one client (roboreel.vlm) to any OpenAI-compatible endpoint
# (vLLM, Ollama, llama.cpp's server, a hosted API). Answers are cached per demo, so
# `python -m roboreel.vlm annotate|instruct suite=... task=...` fills the cache ahead of a sweep
# and the sweep runs without the endpoint. With no base_url and no cached answer it says so.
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
plan:                     # SeeDo: a pick-and-place plan per video, in a fixed vocabulary
  _target_: roboreel.vlm.PlanWriter
  client:
    _target_: roboreel.vlm.VLMClient
    base_url: ${vlm.endpoint.base_url}
    api_key_env: ${vlm.endpoint.api_key_env}
    timeout_s: ${vlm.endpoint.timeout_s}
    max_retries: ${vlm.endpoint.max_retries}
    model: ${oc.env:ROBOREEL_VLM_PLAN_MODEL,gpt-5.4-mini}
    config_hint: vlm.plan.client
  camera: front
  num_frames: 8
  cache_dir: ${vlm.cache_dir}
