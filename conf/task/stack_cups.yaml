id: stack_cups
display_name: "Stack\\Cups"
description: Stack the red cup on the dark blue cup, then stack the light blue cup on top.
max_episode_steps: null      # null: the horizon the task registers (twice the paper's oracle length); set only to shorten runs
paper_oracle_steps: 515
tags: [long-horizon, high-precision, pick-place]
env_kwargs:
  xy_tolerance: 0.015         # success: red and light-blue cups within 1.5 cm (xy) of the dark-blue cup
  min_gap: 0.02               # ... each cup's origin 2-6 cm above the one below (nested: about 4.4 cm)
  max_gap: 0.06
  require_release: true       # ... and no cup held by the gripper
  spawn_x: [-0.08, 0.12]      # cups' xy rectangle (m): in view (the arm hides x < -0.12 near y = 0)
  spawn_y: [-0.22, 0.22]
  spawn_gap: 0.04             # free space between cups' footprints (room for the fingers)
assets: {}                    # e.g. red_cup: {_target_: roboreel.assets.files.mesh_actor, _partial_: true, visual_path: ...}
