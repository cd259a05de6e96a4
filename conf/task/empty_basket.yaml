id: empty_basket
display_name: "Empty\\Basket"
description: Remove the two toys from the basket in any order.
max_episode_steps: null      # null: the horizon the task registers (twice the paper's oracle length); set only to shorten runs
paper_oracle_steps: 498
tags: [long-horizon, pick-place]
env_kwargs:
  xy_margin: 0.0              # success: each toy's xy beyond the basket's inner rim radius plus this
  rest_speed: 0.05            # ... and each toy slower than this (m/s): a flung toy is not out yet
  require_release: true       # ... and neither toy held by the gripper
  basket_max_tilt_deg: 20.0   # ... and the basket upright within this
  basket_max_shift: 0.10      # ... and within this (m) of where it stood at reset
  spawn_x: [-0.05, 0.08]      # basket's xy rectangle (m): basket and toys wholly in view
  spawn_y: [-0.12, 0.12]
  toy_gap: 0.006              # free space between the two toys on the basket's floor
  wall_margin: 0.004          # free space between a toy and the basket's inner wall
  drop: 0.003                 # toys start this far above the floor and settle
assets: {}                    # e.g. panda_toy: {_target_: roboreel.assets.files.mesh_actor, _partial_: true, visual_path: ...}
