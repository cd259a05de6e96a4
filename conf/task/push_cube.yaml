id: push_cube
display_name: "Push\\Cube"
description: Push the cube away from its original position.
max_episode_steps: null      # null: the horizon the task registers (twice the paper's oracle length); set only to shorten runs
paper_oracle_steps: 135
tags: [non-prehensile]
env_kwargs:
  push_distance: 0.05         # success: cube centre moved at least 5 cm in xy from its start
  cube_half_size: 0.025       # the same blue cube as pick_cube
  spawn_half_extent: 0.1
assets: {}                    # e.g. cube: {_target_: roboreel.assets.files.mesh_actor, _partial_: true, visual_path: ...}
