"""A suite's training set in memory: paired robot trajectories and human prompt videos.

`TrainingSet.load` reads, for each training task, the collected robot episodes
(`roboreel.collect`: ``trajectory.h5`` + one MP4 per camera) and the human videos of the
train split (`roboreel.demos.DemoDataset`, ids 0-79). Frames are decoded once at the
learner's image size and cached as ``.npy`` beside their source (memory-mapped after
that), so a training step never decodes video. With ``train.robot_data=lerobot`` the robot
episodes come from the folders' LeRobot export instead, read through `LeRobotDataset`
(`roboreel.training.lerobot_data`).

Leakage is impossible by construction: a robot episode whose seed lies in the bank range,
or a demo id of the evaluation split, is refused (`LeakageError`), never skipped.

Every sample is one robot step paired with a random training video of the same task
(`TrainingSet.sample`): the S state frames up to step t per camera, the proprio at t,
the C actions from t (the last one repeated past the end) and P prompt frames.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field

import numpy as np

from roboreel.collect.record import episode_dirs, read_meta
from roboreel.training.episodes import (  # noqa: F401  (re-exported: the loaders' public names)
    CONTROL_MODE,
    LeakageError,
    RobotEpisode,
    TrainingDataError,
    cached_array,
    collect_command,
    load_robot_episode,
    prompt_indices,
    resize_depth,
    resize_images,
)
from roboreel.training.lerobot_data import load_lerobot_episodes


def visual_signature(meta: dict) -> dict:
    """What a policy trained on this data saw: compared with the evaluation env's at load."""
    return dict(robot_uids=meta["robot_uids"], camera_size=[meta["width"], meta["height"]],
                cameras=list(meta["cameras"]), control_freq=int(meta["fps"]), control_mode=CONTROL_MODE)


def demo_signature(demos) -> dict:
    """The frame size [w, h] and cameras of the human videos a policy was prompted with in training
    (one size per dataset root): what the stand-ins of its evaluation are rendered at
    (`roboreel.protocol.visuals`). Empty without videos."""
    first = next(iter(demos), None)
    if first is None:
        return {}
    height, width = first.size
    return dict(demo_size=[width, height], demo_cameras=list(first.cameras))


MAX_CHUNK = 8  # the longest action chunk the relative-action range is measured for


def action_reference(proprio: np.ndarray) -> np.ndarray:
    """What a relative action is measured from: the arm's joint positions (gripper: 0)."""
    ref = np.zeros((*proprio.shape[:-1], 8), np.float32)
    ref[..., :7] = proprio[..., :7]
    return ref


def relative_actions(ep: RobotEpisode) -> np.ndarray:
    """Every action up to MAX_CHUNK steps ahead, minus the reference at the step it is predicted from."""
    t = np.arange(ep.steps)
    ahead = [ep.actions[np.clip(t + k, None, ep.steps - 1)] - action_reference(ep.proprio[t]) for k in range(MAX_CHUNK)]
    return np.concatenate(ahead)


def without_idle(ep: RobotEpisode, tolerance: float, finger_speed: float = 0.05) -> RobotEpisode:
    """`ep` without its idle steps: every arm target within `tolerance` (rad) of the arm's joints,
    the gripper command unchanged and the fingers at rest. The oracle's planner stops at each
    waypoint (above the cube, ~10 steps; after closing, ~12), so one state is followed in the
    data by "hold" for a while and then by "move", and a policy that sees no clock holds there
    for ever: the learning check's arm came to rest above every unseen cube. OpenVLA drops
    no-op actions from its demonstrations for the same reason. The final state stays; an
    episode that is idle throughout is kept whole."""
    a, q = ep.actions, ep.proprio
    prev_grip = np.concatenate([a[:1, 7], a[:-1, 7]])
    idle = ((np.abs(a[:, :7] - q[:-1, :7]).max(1) < tolerance) & (a[:, 7] == prev_grip)
            & (np.abs(q[:-1, 16:18]).max(1) < finger_speed))  # proprio 16:18: finger joint speeds
    if idle.all() or not idle.any():
        return ep
    keep = np.append(np.flatnonzero(~idle), len(a))  # states kept: the non-idle steps and the last
    return RobotEpisode(ep.name, ep.seed, a[~idle], q[keep], {c: f[keep] for c, f in ep.frames.items()},
                        {c: d[keep] for c, d in ep.depth.items()})


@dataclass
class TaskData:
    """The training data of one task: robot episodes and prompt videos (demo id -> frames)."""

    task: str
    episodes: list[RobotEpisode]
    prompts: dict[int, np.ndarray]
    signature: dict
    fingerprint: list = field(default_factory=list)
    prompt_depth: dict[int, np.ndarray] = field(default_factory=dict)
    prompt_demos: dict = field(default_factory=dict)  # demo id -> Demo (keyframes, the VLM's cache)


def load_collected(task: str, selection, cameras, size, max_episodes: int | None, depth_cameras=()):
    """(episodes, meta of the first) from a `roboreel.collect` folder."""
    folders = episode_dirs(selection.robot_dir)
    if not folders:
        raise TrainingDataError(f"no robot trajectories of {task}/{selection.condition} in {selection.robot_dir}; "
                                f"collect them: {collect_command(task, selection.condition, (224, 224), cameras)}")
    meta = read_meta(folders[0])
    missing = [c for c in cameras if c not in meta["cameras"]]
    if missing:
        raise TrainingDataError(f"{selection.robot_dir} has cameras {meta['cameras']}, the learner reads {list(cameras)}: "
                                f"collect into another folder with cameras={','.join(cameras)}")
    folders = folders[:max_episodes] if max_episodes else folders
    return [load_robot_episode(f, cameras, size, depth_cameras) for f in folders], meta


def load_robot(task: str, selection, cameras, size, max_episodes, depth_cameras, robot_data: str):
    """The task's robot episodes from the collected folders or from their LeRobot export."""
    if robot_data == "collected":
        return load_collected(task, selection, cameras, size, max_episodes, depth_cameras)
    if robot_data != "lerobot":
        raise ValueError(f"train.robot_data={robot_data!r}: expected collected or lerobot")
    if depth_cameras:
        raise TrainingDataError("this learner reads depth, which the LeRobot export does not carry: "
                                "train it with train.robot_data=collected")
    data_root = selection.robot_dir.parents[2]  # <root>/robot/<task>/<condition>
    return load_lerobot_episodes(data_root, task, selection.condition, cameras, size, max_episodes)


def load_task(task: str, selection, cameras, size, prompt_camera: str, max_episodes: int | None,
              depth_cameras=(), robot_data: str = "collected") -> TaskData:
    """Robot episodes and train-split prompt videos of one task (`selection`: training.TrainingSelection)."""
    episodes, meta = load_robot(task, selection, cameras, size, max_episodes, depth_cameras, robot_data)
    prompts = load_prompts(task, selection, prompt_camera, size)
    depth = load_prompt_depth(task, selection, prompt_camera, size) if prompt_camera in depth_cameras else {}
    fingerprint = [[task, e.name, e.seed, e.steps, float(e.actions.sum())] for e in episodes]
    fingerprint += [[task, f"demo{i}", int(len(v))] for i, v in sorted(prompts.items())]
    from roboreel.protocol.training import open_training_demos

    demos = {d.demo_id: d for d in open_training_demos(selection, task, cameras=(prompt_camera,))}
    signature = {**visual_signature(meta), **demo_signature(demos.values())}
    return TaskData(task, episodes, prompts, signature, fingerprint, depth, demos)


def load_prompts(task: str, selection, camera: str, size) -> dict[int, np.ndarray]:
    from roboreel.demos.layout import split_ids
    from roboreel.protocol.training import open_training_demos

    eval_ids = sorted(set(selection.human_ids) - set(split_ids("train")))
    if eval_ids:
        raise LeakageError(f"training demos of {task} include evaluation ids {eval_ids}; only 0-79 train")
    demos = open_training_demos(selection, task, cameras=(camera,))
    h, w = size
    out = {}
    for demo in demos:
        out[demo.demo_id] = cached_array(demo.path / f".{camera}-{h}x{w}.npy",
                                    lambda d=demo: d.frames(camera, range(d.num_frames), size=size))
    return out


def load_prompt_depth(task: str, selection, camera: str, size) -> dict[int, np.ndarray]:
    """The training videos' depth at `size` (demo id -> (N, h, w) metres); missing: the synth command."""
    from roboreel.protocol.training import open_training_demos

    h, w = size
    out = {}
    for demo in open_training_demos(selection, task, cameras=(camera,)):
        if camera not in demo.meta.get("depth_cameras", []):
            raise TrainingDataError(f"{demo.path} has no {camera} depth, which this learner reads; regenerate "
                                    f"the training videos with depth: python -m roboreel.demos synth task={task} "
                                    f"condition={selection.condition} ids=0-79 depth=true")
        out[demo.demo_id] = cached_array(demo.path / f".{camera}-depth-{h}x{w}.npy",
                                    lambda d=demo: resize_depth(d.depth(camera, range(d.num_frames)), size))
    return out


class TrainingSet:
    """The training data of several tasks, and the samples a learner draws from it.

    Attributes:
        tasks: task ids, in the order of their `task_index`.
        signature: the visual signature shared by every task's robot data.
        stats: per-dimension action min / max, proprio mean / std / min / max (float32
            arrays) and each task's mean trajectory length (``mean_steps``).
        fingerprint: sha256 of what was loaded (episodes, seeds, lengths, actions, demos).
    """

    def __init__(self, data: list[TaskData]):
        self.data, self.tasks = data, [d.task for d in data]
        sigs = {json.dumps(d.signature, sort_keys=True) for d in data}
        if len(sigs) > 1:
            raise TrainingDataError(f"the tasks' robot data were recorded differently: {sorted(sigs)}")
        self.signature = data[0].signature
        acts = np.concatenate([e.actions for d in data for e in d.episodes])
        props = np.concatenate([e.proprio for d in data for e in d.episodes])
        deltas = np.concatenate([relative_actions(e) for d in data for e in d.episodes])
        self.stats = dict(action_min=acts.min(0), action_max=acts.max(0), action_mean=acts.mean(0),
                          action_std=acts.std(0) + 1e-6,
                          delta_min=deltas.min(0), delta_max=deltas.max(0),
                          proprio_mean=props.mean(0), proprio_std=props.std(0) + 1e-6,
                          proprio_min=props.min(0), proprio_max=props.max(0),
                          mean_steps=np.array([np.mean([e.steps for e in d.episodes]) for d in data], np.float32))
        blob = json.dumps([d.fingerprint for d in data]).encode()
        self.fingerprint = hashlib.sha256(blob).hexdigest()
        # Every (task, episode, step) with equal weight: long tasks give more samples.
        self._index = np.array([(k, j, t) for k, d in enumerate(data) for j, e in enumerate(d.episodes)
                                for t in range(e.steps)], dtype=np.int64)
        self._p: np.ndarray | None = None  # `weighted`: each row's chance of being drawn

    @classmethod
    def load(cls, suite, tasks, data_root, cameras, size, prompt_camera="front", max_episodes=None,
             demo_ids=None, depth_cameras=(), robot_data="collected"):
        """`demo_ids` narrows the human videos (a stand-in set); an eval id is still refused.
        `depth_cameras` also loads those cameras' depth (robot, and the prompt camera's videos).
        `robot_data`: ``collected`` (roboreel.collect's folders) or ``lerobot`` (their export,
        read through LeRobotDataset: `roboreel.training.lerobot_data`)."""
        from dataclasses import replace

        from roboreel.protocol.training import training_selection

        def selection(task):
            sel = training_selection(suite, task, data_root)
            return replace(sel, human_ids=tuple(int(i) for i in demo_ids)) if demo_ids else sel

        return cls([load_task(t, selection(t), tuple(cameras), tuple(size), prompt_camera, max_episodes,
                              tuple(depth_cameras), robot_data) for t in tasks])

    def without_idle(self, tolerance: float | None) -> TrainingSet:
        """This set with each episode's idle steps dropped (`without_idle`; None: unchanged)."""
        if tolerance is None:
            return self
        from dataclasses import replace

        return TrainingSet([replace(d, episodes=[without_idle(e, tolerance) for e in d.episodes],
                                    fingerprint=d.fingerprint + [["idle_tolerance", float(tolerance)]])
                            for d in self.data])

    def weighted(self, weights: dict | None) -> TrainingSet:
        """This set drawn with each task's steps `weights[task]` times as likely as another task's
        (a task not named: 1); None: unchanged, every step equally likely."""
        if not weights:
            return self
        unknown = sorted(set(weights) - set(self.tasks))
        if unknown or any(float(w) <= 0 for w in weights.values()):
            raise TrainingDataError(f"train.task_weights={dict(weights)}: weights must be positive and name "
                                    f"the training tasks {self.tasks} (unknown: {unknown})")
        w = np.array([float(weights.get(t, 1.0)) for t in self.tasks])[self._index[:, 0]]
        self._p = w / w.sum()
        return self

    def __len__(self) -> int:
        return len(self._index)

    def summary(self) -> dict:
        return {d.task: dict(episodes=len(d.episodes), steps=int(sum(e.steps for e in d.episodes)),
                             prompts=len(d.prompts)) for d in self.data}

    def draw(self, rng: np.random.Generator, batch: int) -> np.ndarray:
        """`batch` random (task index, episode index, step) rows, every step equally likely unless `weighted`."""
        if self._p is None:
            return self._index[rng.integers(0, len(self._index), size=batch)]
        return self._index[rng.choice(len(self._index), size=batch, p=self._p)]

    def sample(self, rng: np.random.Generator, batch: int, state_frames: int, chunk: int,
               prompt_frames: int, robot_video_frames: int = 0, prompts_per_task: int | None = None,
               state_stride: int = 1) -> dict:
        """A batch of numpy arrays (see the module docstring).

        `robot_video_frames` > 0 adds that many frames spread over each sample's whole robot
        episode (front camera). With `prompts_per_task`, the batch holds at most that many
        prompt clips per task (``prompt`` (K, P, ...)) and ``prompt_index`` (B,) says which
        clip each sample is paired with: still a random video of its task, but the image
        encoder sees K clips, not B (what makes a CPU preset affordable).

        `state_stride` spaces the state frames: a policy that executes chunks of C actions
        open loop sees a frame only every C steps, so its history must be sampled so too.
        """
        picks = self.draw(rng, batch)
        out: dict = {"task_index": picks[:, 0].copy(), "state": {}, "prompt": [], "robot_video": []}
        clips: dict[int, list[int]] = {}
        prompt_index = []
        cams = list(self.data[0].episodes[0].frames)
        states = {c: [] for c in cams}
        proprio, actions = [], []
        for k, j, t in picks:
            d = self.data[k]
            ep = d.episodes[j]
            hist = np.clip(t - state_stride * np.arange(state_frames - 1, -1, -1), 0, None)
            for c in cams:
                states[c].append(ep.frames[c][hist])
            proprio.append(ep.proprio[t])
            actions.append(ep.actions[np.clip(np.arange(t, t + chunk), None, ep.steps - 1)])
            own = clips.setdefault(int(k), [])
            if prompts_per_task is None or len(own) < prompts_per_task:
                video = d.prompts[list(d.prompts)[rng.integers(0, len(d.prompts))]]
                own.append(len(out["prompt"]))
                out["prompt"].append(video[prompt_indices(len(video), prompt_frames, rng)])
                prompt_index.append(own[-1])
            else:
                prompt_index.append(own[rng.integers(0, len(own))])
            if robot_video_frames:
                out["robot_video"].append(ep.frames[cams[0]][prompt_indices(len(ep.proprio), robot_video_frames, rng)])
        out["state"] = {c: np.stack(v) for c, v in states.items()}
        out["proprio"], out["actions"] = np.stack(proprio), np.stack(actions)
        out["prompt"], out["prompt_index"] = np.stack(out["prompt"]), np.asarray(prompt_index)
        out["robot_video"] = np.stack(out["robot_video"]) if robot_video_frames else None
        return out
