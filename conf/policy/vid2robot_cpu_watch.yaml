# The observation check's Vid2Robot (issue 39): the learning check's cpu preset trained on two
# tasks that start from the same scenes (pick_cube, push_cube), so only the video says which to do,
# with the prompt-swap hinge (baselines.vid2robot.learner): each sample's action must be less
# likely under the other task's prompt than under its own. Without it the recipe ignored the
# prompt (results/observation_check/README.md).
#   scripts/observation_check.sh [data|train|eval]
defaults:
  - vid2robot_cpu
  - _self_
name: vid2robot_cpu_watch
display_name: Vid2Robot (cpu preset, prompt-swap hinge)
tasks: [pick_cube, push_cube]
learner:
  prompt_swap_weight: 3.0         # attempt 2 (results/observation_check): 1.0 had not moved the hinge in 1,000 steps
  prompt_swap_margin: 0.5
