"""PointPolicy (the PD suite's baseline): end-effector and object keypoints in, future
end-effector keypoints out, actions by a rigid fit and a waypoint controller.

Built so far: `geometry.py` (the 9 gripper points, the SVD rigid fit with reflections
rejected). The model, learner, policy and presets are the open part of issue 14.
"""
