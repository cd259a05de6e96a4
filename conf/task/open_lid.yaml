id: open_lid
display_name: "Open\\Lid"
description: Pick up the lid on the pot and place it on the table.
max_episode_steps: null      # null: the horizon the task registers (twice the paper's oracle length); set only to shorten runs
paper_oracle_steps: 268
tags: [pick-place]
env_kwargs:
  xy_margin: 0.0              # success: lid centre at least the pot's radius (plus this) from its axis
  table_z: 0.0                # ... lid centre z between this and the pot's rim
  require_released: true      # ... the gripper has let go (on the table, not held)
  rest_speed: 0.05            # ... and the lid moves slower than this (m/s)
  spawn_x: [-0.1, 0.1]        # x >= -0.1: not hidden behind the hand from the front camera
  spawn_y: [-0.15, 0.15]
assets: {}                    # e.g. lid: {_target_: roboreel.assets.files.mesh_actor, _partial_: true, visual_path: ...}
