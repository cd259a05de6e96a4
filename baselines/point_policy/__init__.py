"""PointPolicy (the PD suite's baseline): end-effector and object keypoints in, future
end-effector keypoints out, actions by a rigid fit and a waypoint controller.

* `geometry.py`: the 9 gripper points, the SVD rigid fit (reflections flagged);
* `data.py`: the task's PD keypoint tracks, the hand retargeted onto the gripper points;
* `model.py`: PointGPT, a point projector over a short history and a small causal transformer;
* `learner.py`: the `train.py` learner (one model per task);
* `policy.py`: the batched policy (retarget, predict, fit, IK, drive to the waypoint).
"""
