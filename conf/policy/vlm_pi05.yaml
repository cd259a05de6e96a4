# VLM + pi0.5: the VLM (the paper: Qwen3-VL-4B) writes one instruction per video through the VLM
# client (vlm.instruct in conf/config.yaml; fill its cache ahead of a sweep with
# python -m roboreel.vlm instruct suite=<suite> task=<task>); the language-conditioned pi0.5
# trains on the instructions of its training videos and acts on the shown video's, with the VLM
# expert frozen. With no endpoint and no cached answer, each rollout records the error saying so.
defaults:
  - expert_pi05
  - _self_
name: vlm_pi05
display_name: VLM + $\pi_{0.5}$~\cite{pi05}
order: 1
net:
  train_expert_only: true    # the paper: action expert fine-tuned, VLM frozen
  grad_checkpointing: true   # the paper ("bfloat16 precision, gradient checkpointing"); LeRobot's pi0
                             # already runs both experts' layers in bfloat16. Its normalisation statistics
                             # (the paper: estimated from 5,000 batches) are computed exactly over the training set.
learner:
  lr: 2.5e-5
  warmup_steps: 0            # cosine to 0.1x over the whole run, no warm-up (the paper)
train:
  steps: 30000
  batch_size: 32
model:
  prompt:
    source: instruction
    instructions: ${vlm.instruct}
