# VLM + pi0.5: the VLM (the paper: Qwen3-VL-4B) writes one instruction per shown video through
# the VLM client (vlm.instruct in conf/config.yaml; fill its cache ahead of a sweep with
# python -m roboreel.vlm instruct suite=<suite> task=<task>); the language-conditioned pi0.5
# acts on it. With no endpoint and no cached answer each rollout records the error saying so.
defaults:
  - expert_pi05
  - _self_
name: vlm_pi05
display_name: VLM + $\pi_{0.5}$~\cite{pi05}
order: 1
model:
  prompt:
    source: instruction
    instructions: ${vlm.instruct}
