# Video-conditioned pi0.5, keyframe frames (BPP-inspired): the same policy, its 32 demo frames
# drawn around the video's keyframes with weight 1 / (d + eps). Keyframes come from the demo's
# keyframes.json: VLM answers saved by python -m roboreel.vlm annotate ... save=true (the
# paper: GPT-5.4-mini), or the stand-ins' ground truth.
defaults:
  - vid_pi05_uniform
  - _self_
name: vid_pi05_keyframes
display_name: Vid. Cond. $\pi_{0.5}$~\cite{pi05} (Keyframes)
order: 3
model:
  demo:
    selection: keyframes
    eps: 1.0
