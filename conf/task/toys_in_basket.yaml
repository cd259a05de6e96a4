id: toys_in_basket
display_name: "Toys in\\Basket"
description: Pick up the two toys and place them in the basket in any order.
max_episode_steps: null      # null: the horizon the task registers (twice the paper's oracle length); set only to shorten runs
paper_oracle_steps: 436
tags: [long-horizon, pick-place]
env_kwargs:
  xy_margin: 0.0              # success: each toy's xy within the basket's inner rim radius less this
  rim_margin: 0.0             # ... and its origin this far below the rim
  require_release: true       # ... and neither toy held by the gripper
  basket_x: [-0.1, 0.08]      # basket centre's xy rectangle (m): wholly in view
  basket_y: [-0.12, 0.12]
  toy_x: [-0.1, 0.12]         # toys' xy rectangle (the arm hides x < -0.12 near y = 0)
  toy_y: [-0.22, 0.22]
  spawn_gap: 0.04             # free space between the toys' footprints
  basket_gap: 0.08            # ... and between each toy's and the basket's (the hand is 20 cm wide)
assets: {}                    # e.g. basket: {_target_: roboreel.assets.files.mesh_actor, _partial_: true, visual_path: ...}
