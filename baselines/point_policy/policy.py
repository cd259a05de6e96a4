"""PointPolicy at evaluation: keypoints in, a waypoint for the gripper, a joint-space drive to it.

Each query reads the policy's `keypoints` observation (the same points the training tracks
hold, in the same order: `roboreel.demos.synth.keypoints_now`), retargets the hand onto the 9
gripper points (`data.retarget`, as in training), and appends the frame to the sub-env's
history (the first frame repeated until the history is full). The model predicts the next
waypoints; the first is turned into a TCP pose by the rigid fit, into joints by IK from the
observed joints, and held as the joint target for `stride` steps (the waypoint controller:
the arm's PD drive reaches it or times out, then the policy is queried again; training spaces
waypoints `stride` frames apart). Measured on 10 overfit push_cube tracks: a linear joint path
to the waypoint instead left the arm lagging the tracks it learned (2 of 10 successes). A reflected fit or an unreachable pose keeps the previous target; both are
counted in `policy_info`.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import sapien
import torch
from transforms3d.quaternions import mat2quat

from baselines.point_policy.data import retarget
from baselines.point_policy.geometry import tcp_target
from baselines.point_policy.model import PointGPT
from roboreel.oracles.planner import ObservedPlanner
from roboreel.policies.base import EnvSpec, Episode
from roboreel.policies.learned import TrainedPolicy, checkpoint_provenance
from roboreel.tasks.proprio import PROPRIO_LAYOUT


class TrainedPointPolicy(TrainedPolicy):
    """Args:
        checkpoint: a `train.py` checkpoint of one task (``<...>/PD/<task>/last.pt``).
        name, condition: the policy and training suite, to name the train command if missing.
        closed_above: P(closed) above which the gripper is commanded shut.
    """

    observations = ("proprio", "keypoints")
    train_suffix = " train.tasks=[<task>]"  # one checkpoint a task

    def __init__(self, checkpoint: str, name: str = "point_policy", condition: str = "PD", closed_above: float = 0.5):
        self.path = str(checkpoint)
        self.ckpt = self.load_checkpoint(self.path, name, condition)
        a = self.ckpt["model_args"]
        n = a["net"]
        self.stride, self.names, self.closed_above = int(n["stride"]), list(a["names"]), float(closed_above)
        self.net = PointGPT(a["num_points"], int(n["history"]), int(n["future"]), n["width"], n["layers"], n["heads"],
                            n["dropout"], stats=self.ckpt["stats"])
        self.net.load_state_dict((self.ckpt.get("ema") or {}).get("model") or self.ckpt["model"])
        self.net.eval().requires_grad_(False)
        self.task = list(self.ckpt["tasks"])[0]

    def setup(self, spec: EnvSpec) -> None:
        super().setup(spec)
        if spec.task and spec.task != self.task:
            raise ValueError(f"{self.path} is PointPolicy's {self.task} model (one per task), not {spec.task}'s: "
                             f"train it with python train.py policy=<preset> suite=PD train.tasks=[{spec.task}]")
        fps = float(self.ckpt["signature"]["fps"])
        if abs(fps - spec.control_freq) > 1e-6:
            raise ValueError(f"{self.path} learned waypoints from tracks at {fps} fps; this env controls at "
                             f"{spec.control_freq} Hz (its stride would mean another time step)")
        self.planners = [ObservedPlanner(spec.robot_uids, spec.control_freq) for _ in range(spec.num_envs)]
        self.history = [deque(maxlen=self.net.history) for _ in range(spec.num_envs)]
        self.targets: list = [None] * spec.num_envs
        self.counts = [dict() for _ in range(spec.num_envs)]

    def reset(self, episodes: list[Episode], env_idx) -> None:
        for i in map(int, env_idx):
            self.history[i].clear()
            self.targets[i] = None
            self.counts[i] = dict(queries=0, reflections=0, ik_failures=0)

    @torch.no_grad()
    def act(self, obs: dict, env_idx) -> np.ndarray:
        frames = []
        for b, i in enumerate(map(int, env_idx)):
            grip, objects, _ = retarget(np.asarray(obs["keypoints"][b], np.float64), self.names)
            hist = self.history[i]
            frame = np.concatenate([grip, objects]).astype(np.float32)
            while len(hist) < hist.maxlen - 1:
                hist.append(frame)
            hist.append(frame)
            frames.append(np.stack(hist))
        points, closed = self.net.predict(torch.from_numpy(np.stack(frames)))
        return np.stack([self._drive(int(i), np.asarray(obs["proprio"][b], np.float64), points[b, 0].numpy(),
                                     float(closed[b, 0])) for b, i in enumerate(env_idx)])

    def _drive(self, i: int, proprio: np.ndarray, waypoint: np.ndarray, p_closed: float) -> np.ndarray:
        """`stride` steps holding the waypoint's IK solution as the joint target (the current joints: none yet)."""
        counts, qpos = self.counts[i], proprio[PROPRIO_LAYOUT["qpos"]]
        counts["queries"] += 1
        fit, _ = tcp_target(waypoint)
        target = self.targets[i]
        if fit.reflected:
            counts["reflections"] += 1
        else:
            planner = self.planners[i]
            planner.observe(qpos)
            solution = planner.ik(sapien.Pose(p=fit.translation, q=mat2quat(fit.rotation)))
            if solution is None:
                counts["ik_failures"] += 1
            else:
                target = self.targets[i] = solution
        goal = qpos[:7] if target is None else np.asarray(target)[:7]
        arm = np.repeat(goal[None], self.stride, axis=0)  # the PD controller drives there; next query after
        gripper = np.full((self.stride, 1), -1.0 if p_closed > self.closed_above else 1.0)
        return np.hstack([arm, gripper]).astype(np.float32)

    def episode_info(self, env_idx) -> list[dict]:
        return [dict(self.counts[int(i)]) for i in env_idx]

    def provenance(self) -> dict:
        return checkpoint_provenance(self.ckpt, [])
