id: bowl_in_plate
display_name: "Bowl in\\Plate"
description: Pick up the bowl and place it on the plate.
max_episode_steps: null      # null: the horizon the task registers (twice the paper's oracle length); set only to shorten runs
paper_oracle_steps: 262
tags: [pick-place]
env_kwargs:
  xy_margin: 0.0              # success: bowl centre within the plate's radius (minus this) in xy
  z_tolerance: 0.005          # ... bowl bottom between plate floor - this and plate rim + this
  require_released: true      # ... the gripper has let go (resting, not held)
  rest_speed: 0.05            # ... and the bowl moves slower than this (m/s)
  spawn_x: [-0.12, 0.12]      # x >= -0.12: not hidden behind the hand from the front camera
  spawn_y: [-0.18, 0.18]      # |y| <= 0.18: the plate stays inside the front camera's view
  spawn_gap: 0.02             # least free space between the bowl's and the plate's footprints
assets: {}                    # e.g. bowl: {_target_: roboreel.assets.files.mesh_actor, _partial_: true, visual_path: ...}
