"""SeeDo: a VLM turns the demo into a pick-and-place plan; primitives execute it; no training.

* `plan.py`: the plan checked against the scene (order, objects) before the robot moves;
* `primitives.py`: task-agnostic pick / place on / place in on the oracle's motion planning,
  from the policy's observations (joints, TCP, object poses) alone;
* `policy.py`: the batched policy (`planner: vlm` through `roboreel.vlm.PlanWriter`, or
  `expert`, the plan written from the task description: the offline reference row).
"""

from baselines.seedo.policy import SeeDoPolicy

__all__ = ["SeeDoPolicy"]
