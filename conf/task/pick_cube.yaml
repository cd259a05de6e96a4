id: pick_cube
display_name: "Pick\\Cube"
description: Lift the cube above the table.
max_episode_steps: null      # null: the horizon the task registers (twice the paper's oracle length); set only to shorten runs
paper_oracle_steps: 139
tags: [pick-place]
env_kwargs:
  lift_height: 0.03           # success: cube bottom at least 3 cm above the table
  require_grasp: true         # ... and held by the gripper (a flicked cube is not lifted)
  cube_half_size: 0.025
  spawn_half_extent: 0.1
assets: {}                    # e.g. cube: {_target_: roboreel.assets.files.mesh_actor, _partial_: true, visual_path: ...}
