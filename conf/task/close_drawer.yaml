id: close_drawer
display_name: "Close\\Drawer"
description: Close the bottom drawer.
max_episode_steps: null      # null: the horizon the task registers (twice the paper's oracle length); set only to shorten runs
paper_oracle_steps: 185
tags: [articulated]
env_kwargs:
  close_fraction: 0.5         # success: pushed in by at least half of the opening at reset
  open_frac_range: [0.55, 0.9]  # the drawer's opening at reset, fraction of its 20 cm travel
  cabinet_xy: [0.05, 0.3]     # nominal root xy (to the robot's left)
  cabinet_xy_jitter: 0.02     # +- per axis
  cabinet_yaw_deg: 60.0       # front half way between the robot and the table centre
  cabinet_yaw_jitter_deg: 8.0
assets: {}                    # e.g. cabinet: {_target_: roboreel.assets.files.urdf_articulation, _partial_: true, urdf_path: ...}
