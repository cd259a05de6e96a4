# The zero action of an absolute joint controller: hold the start pose (plumbing check).
name: zero
display_name: Zero action
family: reference
order: 2
tasks: null
model:
  _target_: roboreel.policies.reference.ZeroMotionPolicy
