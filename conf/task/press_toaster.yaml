id: press_toaster
display_name: "Press\\Toaster"
description: Press the toaster down to the bottom.
max_episode_steps: null      # null: the horizon the task registers (twice the paper's oracle length); set only to shorten runs
paper_oracle_steps: 112
tags: [articulated, high-precision]
env_kwargs:
  press_fraction: 0.8         # success: slider travelled down at least 80 % of its range
  spawn_x: [-0.06, 0.1]       # toaster root xy, uniform in this box ...
  spawn_y: [0.16, 0.3]
  gripper_keep_out: 0.07      # ... with its outline this far from the resting TCP's xy
  toaster_yaw_deg: 90.0       # lever face towards the table centre (-y)
  toaster_yaw_jitter_deg: 20.0
assets: {}                    # e.g. toaster: {_target_: roboreel.assets.files.urdf_articulation, _partial_: true, urdf_path: ...}
