"""PointPolicy's training set: keypoint tracks of the PD videos, retargeted onto the gripper.

The PD suite trains on the keypoint tracks of a task's PD videos (all 100; `train.demo_ids`
narrows them). A track holds the hand's points (the stand-ins: the TCP and the two fingertip
pads; a real dataset: the retargeted hand) and each task object's points. Retargeting puts
the 9 gripper points (`geometry.gripper_points`) on the hand: at the TCP, the closing axis
from fingertip to fingertip, the approach axis the one across it nearest straight down (the
hand's points fix no turn about the closing axis; a top-down hand is the tasks' grasp), the
opening the pads' distance. The same retargeting reads the policy's `keypoints` observation
at evaluation, so the model sees one kind of point in both.

A sample: `history` frames spaced `stride` apart ending at frame t (the start repeated
before the first frame), and the gripper points at t + stride, ..., t + future x stride
(the end repeated after the last), with whether the hand is closed there.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass

import numpy as np

from baselines.point_policy.geometry import MAX_OPENING, points_in_world
from roboreel.training.data import TrainingDataError

HAND_POINTS = ("tcp", "left_fingertip", "right_fingertip")
PAD_INSET = 0.00758   # m: each fingertip keypoint sits this far inside its finger's pad
CLOSED_BELOW = 0.07   # m: an opening below this is a closed hand (open: 0.08)
DOWN = np.array([0.0, 0.0, -1.0])


def hand_frame(tcp: np.ndarray, left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, float]:
    """Rotation (3, 3) of the retargeted TCP frame and the opening, from the hand's 3 points."""
    closing = left - right
    dist = float(np.linalg.norm(closing))
    y = closing / dist if dist > 1e-6 else np.array([0.0, 1.0, 0.0])
    z = DOWN - (DOWN @ y) * y
    z = z / np.linalg.norm(z) if np.linalg.norm(z) > 1e-6 else np.array([1.0, 0.0, 0.0])
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=1), float(np.clip(dist - 2 * PAD_INSET, 0.0, MAX_OPENING))


def retarget(points: np.ndarray, names: list[str]) -> tuple[np.ndarray, np.ndarray, float]:
    """(9 gripper points, object points (Ko, 3), opening) of one frame's keypoints (K, 3)."""
    idx = {n: k for k, n in enumerate(names)}
    missing = [n for n in HAND_POINTS if n not in idx]
    if missing:
        raise TrainingDataError(f"keypoint tracks lack the hand points {missing} (they have {names}); PointPolicy "
                                "retargets the TCP and the two fingertips")
    tcp, left, right = (np.asarray(points[idx[n]], np.float64) for n in HAND_POINTS)
    rot, opening = hand_frame(tcp, left, right)
    objects = np.asarray([points[k] for k, n in enumerate(names) if n not in HAND_POINTS], np.float64)
    return points_in_world(rot, tcp, opening), objects.reshape(-1, 3), opening


def retarget_track(points_3d: np.ndarray, names: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per frame: gripper points (T, 9, 3), object points (T, Ko, 3), openings (T,), float32."""
    frames = [retarget(p, names) for p in points_3d]
    grip, objs, opening = zip(*frames, strict=True)
    return np.stack(grip).astype(np.float32), np.stack(objs).astype(np.float32), np.asarray(opening, np.float32)


@dataclass
class Track:
    """One demo's retargeted track."""

    demo_id: int
    gripper: np.ndarray   # (T, 9, 3)
    objects: np.ndarray   # (T, Ko, 3)
    closed: np.ndarray    # (T,) bool


class KeypointSet:
    """The keypoint training set of one task (PointPolicy trains one model per task).

    Attributes:
        task, names: the task and its keypoint names (the order the env's observation uses).
        stats: point mean / std (3,), the gripper step's std (scalar), the frame rate.
        signature: what the evaluation must match (the keypoint names, the frame rate).
        fingerprint: sha256 of the demo ids and tracks.
    """

    def __init__(self, task: str, names: list[str], tracks: list[Track], fps: float):
        if not tracks:
            raise TrainingDataError(f"no PD keypoint tracks for {task}")
        self.task, self.names, self.tracks = task, list(names), tracks
        pts = np.concatenate([np.concatenate([t.gripper, t.objects], 1).reshape(-1, 3) for t in tracks])
        steps = np.concatenate([(t.gripper[1:] - t.gripper[:-1]).reshape(-1) for t in tracks])
        self.stats = dict(point_mean=pts.mean(0), point_std=pts.std(0) + 1e-6,
                          step_std=np.float32(steps.std() + 1e-6), fps=np.float32(fps))
        self.signature = dict(source="keypoints", names=self.names, fps=float(fps))
        h = hashlib.sha256(json.dumps([task, self.names, [t.demo_id for t in tracks]]).encode())
        for t in tracks:
            h.update(t.gripper.tobytes())
            h.update(t.objects.tobytes())
        self.fingerprint = h.hexdigest()
        self._index = np.array([(j, k) for j, t in enumerate(tracks) for k in range(len(t.gripper))], np.int64)

    @classmethod
    def load(cls, suite, task: str, data_root, demo_ids=None) -> KeypointSet:
        from dataclasses import replace

        from roboreel.protocol.training import open_training_demos, training_selection

        sel = training_selection(suite, task, data_root)
        if not sel.needs_keypoints:
            raise TrainingDataError(f"PointPolicy trains on keypoint tracks: suite {suite.name} trains on videos "
                                    "(use suite=PD)")
        if demo_ids:
            sel = replace(sel, human_ids=tuple(int(i) for i in demo_ids))
        demos = open_training_demos(sel, task, cameras=("front",))  # missing ones: listed, with the synth command
        tracks, names, fps = [], None, None
        for demo in demos:
            kp = demo.keypoints
            if kp is None:
                raise TrainingDataError(f"{demo.path}: no keypoints.npz; render the PD stand-ins with "
                                        f"python -m roboreel.demos synth task={task} condition=PD")
            names = names or kp.names
            if kp.names != names:
                raise TrainingDataError(f"{demo.path}: keypoints {kp.names} differ from the other demos' {names}")
            grip, objs, opening = retarget_track(kp.points_3d, kp.names)
            tracks.append(Track(demo.demo_id, grip, objs, opening < CLOSED_BELOW))
            fps = fps or float(demo.fps)
        return cls(task, names, tracks, fps)

    def __len__(self) -> int:
        return len(self._index)

    def summary(self) -> dict:
        return {self.task: dict(demos=len(self.tracks), frames=int(len(self._index)))}

    def sample(self, rng: np.random.Generator, batch: int, history: int, future: int, stride: int) -> dict:
        """`batch` windows: inputs (B, H, 9 + Ko, 3), targets (B, F, 9, 3), closed (B, F), current (B, 9, 3)."""
        picks = self._index[rng.integers(0, len(self._index), size=batch)]
        inputs, targets, closed, current = [], [], [], []
        for j, k in picks:
            t = self.tracks[j]
            last = len(t.gripper) - 1
            past = np.clip(k - stride * np.arange(history - 1, -1, -1), 0, last)
            ahead = np.clip(k + stride * np.arange(1, future + 1), 0, last)
            inputs.append(np.concatenate([t.gripper[past], t.objects[past]], 1))
            targets.append(t.gripper[ahead])
            closed.append(t.closed[ahead])
            current.append(t.gripper[k])
        return dict(inputs=np.stack(inputs), targets=np.stack(targets), closed=np.stack(closed).astype(np.float32),
                    current=np.stack(current))
