# Uniformly random absolute joint targets: the lower bound.
name: random
display_name: Random
family: reference
order: 1
tasks: null
model:
  _target_: roboreel.policies.reference.RandomPolicy
  chunk: 1
