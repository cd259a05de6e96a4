# pi0.5 given the task's written description (a reference row: it runs with no VLM).
# Language-conditioned: no demo video, so no demonstration prefix.
defaults:
  - vid_pi05_uniform
  - _self_
name: expert_pi05
display_name: Expert + $\pi_{0.5}$~\cite{pi05}
family: explicit
order: 2
model:
  prompt:
    source: description
  demo: null
  obs_keys:
    demo_frames: null
    demo_frame_ids: null
