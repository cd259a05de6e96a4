# SeeDo with the plan written from the task description instead of a VLM's: the offline
# reference row (no endpoint needed), labelled as such in the table.
defaults:
  - seedo
  - _self_
name: seedo_expert
display_name: SeeDo (expert plan)
family: reference
order: 3
planner: expert
