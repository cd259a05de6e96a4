# SeeDo: a VLM (vlm.plan in conf/config.yaml) watches the shown video and writes a pick-and-place
# plan in a fixed vocabulary (pick X / place_on Y / place_in Y, X and Y the scene's object names or
# the table); task-agnostic primitives on the oracle's motion planning execute it with ground-truth
# object poses (the policy's object_poses observation). No training, so its WD and ED cells are the
# same experiment. Fill the plan cache ahead of a sweep with
#   python -m roboreel.vlm plan suite=<suite> task=<task>
# With no endpoint and no cached plan, each rollout records the error saying so; the offline
# reference row is policy=seedo_expert.
name: seedo
display_name: SeeDo~\cite{seedo}
family: explicit
order: 0
planner: vlm
reuses: {ED: WD}        # it trains on nothing: its ED cell is its WD cell (the ED table reads those records)
tasks: [bowl_in_plate, empty_basket, open_lid, stack_cups, toys_in_basket]  # its vocabulary: pick-and-place
model:
  _target_: baselines.seedo.SeeDoPolicy
  planner: ${policy.planner}
  name: ${policy.name}
  plans: ${vlm.plan}
  expert_plans:             # written from each task's description (conf/task/<task>.yaml)
    bowl_in_plate: [pick bowl, place_on plate]
    empty_basket: [pick panda_toy, place_on table, pick elephant_toy, place_on table]
    open_lid: [pick lid, place_on table]
    stack_cups: [pick red_cup, place_in dark_blue_cup, pick light_blue_cup, place_in red_cup]
    toys_in_basket: [pick panda_toy, place_in basket, pick elephant_toy, place_in basket]
