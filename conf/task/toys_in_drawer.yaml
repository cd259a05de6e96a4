id: toys_in_drawer
display_name: "Toy in\\Drawer"
description: Pick up the panda toy and place it in the drawer, then close the drawer.
max_episode_steps: null      # null: the horizon the task registers (twice the paper's oracle length); set only to shorten runs
paper_oracle_steps: 489
tags: [long-horizon, articulated, pick-place]
env_kwargs:
  close_fraction: 0.5         # success: drawer pushed in by at least half of its opening at reset ...
  inside_margin: 0.0          # ... and the toy's centre this far inside the drawer's inner walls
  open_frac_range: [0.8, 0.95]  # the drawer's opening at reset, fraction of its 20 cm travel
  cabinet_xy: [0.05, 0.3]     # nominal root xy (to the robot's left), as in close_drawer
  cabinet_xy_jitter: 0.02
  cabinet_yaw_deg: 60.0
  cabinet_yaw_jitter_deg: 8.0
  toy_spawn_x: [-0.15, 0.12]  # toy xy box, rejection-sampled clear of the cabinet and drawer
  toy_spawn_y: [-0.25, -0.08]
assets: {}                    # e.g. panda_toy: {_target_: roboreel.assets.files.mesh_actor, _partial_: true, visual_path: ...}
