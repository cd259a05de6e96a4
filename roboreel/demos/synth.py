"""The stand-in demonstration generator: oracle rollouts rendered from the calibrated cameras.

The paper's human videos cannot be downloaded here, so `synthesize` renders a stand-in
set in the same layout (`roboreel.demos.layout`): for each demo id, the task's oracle
solves an episode seeded from ``DEMO_SEED_START + demo_id`` and every control step is
recorded from each camera of the rig (RGB, depth in millimetres, ``t = i / 30``) until
the env reports success, followed by a short hold (the evaluation, too, stops at
success). Each demo says it is a stand-in (``stand_in: true`` and its ``source`` in
meta.json), carries ground-truth keyframes (gripper commands, grasps made and released,
sub-goals reached) and, for PD, keypoint tracks of the gripper and the task objects with
their projections into every camera. ``<root>/cameras.json`` gets the rig's calibration.

Demos already complete are skipped, and each is written atomically (`DemoWriter`), so
the generator is resumable: kill it and run it again. Nothing here depends on the task
beyond the shared env interface (`task_objects`, the oracle registry).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from roboreel.demos.layout import (
    CALIBRATION,
    CAMERAS,
    FPS,
    DemoDataError,
    check_cameras,
    check_condition,
    demo_dir,
    find_missing,
    format_ids,
    read_json,
)

SYNTH_VERSION = "0.1.0"
OBS_MODE = "rgb+depth+segmentation"
# (width, height) of a stand-in demo where nothing names one: neither the command nor the
# checkpoint of the policy shown it (roboreel.protocol.visuals). Small: rendered on a CPU.
STAND_IN_SIZE = (128, 128)
HOLD_FRAMES = 10  # a third of a second of stillness after success closes every demo
RETRY_SEED_STRIDE = 1000  # try k of demo i uses seed DEMO_SEED_START + i + 1000 k
MANISKILL_FIRST_SEED = 2022  # the seed of the reset a ManiSkill env does when it is made (BaseEnv.__init__)
# Fingertip pads in each finger link's frame: the centre of the distal collision box of
# ManiSkill's Panda (panda_v3.urdf), which the low-poly visuals render as well.
FINGERTIPS = {
    "left_fingertip": ("panda_leftfinger", (0.0, 0.00758, 0.04525)),
    "right_fingertip": ("panda_rightfinger", (0.0, -0.00758, 0.04525)),
}
# SAPIEN camera axes (x forward, y left, z up) of each OpenCV axis (x right, y down, z forward).
SAPIEN_FROM_OPENCV = np.array(
    [[0.0, 0.0, 1.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)

# observe(demo_id, frame_index, obs, env): called on every recorded frame (tests read the
# rendered segmentation there); a retried demo starts again at frame 0.
Observer = Callable[[int, int, dict, object], None]


class SynthesisError(RuntimeError):
    """Some demos could not be generated: the oracle failed on every seed tried."""


@dataclass
class Rollout:
    """What one recorded oracle episode produced besides the frames (which are streamed)."""

    success: bool = False
    reason: str | None = None
    num_frames: int = 0
    events: list[dict] = field(default_factory=list)
    names: list[str] = field(default_factory=list)  # keypoints, when tracked
    kinds: list[str] = field(default_factory=list)
    points_3d: list[np.ndarray] = field(default_factory=list)  # (K, 3) per frame


def synthesize(
    root: str | Path,
    task: str,
    condition: str,
    ids: Iterable[int],
    *,
    width: int = STAND_IN_SIZE[0],
    height: int = STAND_IN_SIZE[1],
    cameras: Sequence[str] = CAMERAS,
    depth: bool = True,
    keypoints: bool | None = None,
    max_tries_per_demo: int = 5,
    log: Callable[[str], None] | None = print,
    observe: Observer | None = None,
    jobs: int = 1,
) -> list[int]:
    """Render the stand-in demos `ids` of one task and condition under `root`.

    Args:
        root: dataset root (`data.root` of the demos).
        task: task id (see `roboreel.tasks.TASKS`); it needs an oracle solver.
        condition: "ND" (clean), "WD" (distracted) or "PD" (clean, with keypoint tracks).
        ids: demo ids; complete demos are skipped (resumable, cached).
        width, height: frame size (even numbers; yuv420p needs it).
        cameras: cameras of the rig to render.
        depth: also write each camera's depth.
        keypoints: write keypoints.npz; None means only for PD.
        max_tries_per_demo: seeds tried per demo when the oracle fails.
        log: where the one line per demo goes (None: silent).
        observe: optional hook called on every recorded frame (see `Observer`).
        jobs: processes rendering the missing demos (dealt round-robin; the same files as one
            process: a demo depends on its id alone, see `fresh_scene`). An `observe` hook
            needs jobs=1; with jobs > 1 each process prints its lines if `log` is given.

    Returns:
        The ids written by this call (sorted); complete demos are not among them.

    Raises:
        SynthesisError: after all other demos are written, naming those that failed.
        DemoDataError: an incomplete demo that is not a stand-in (never overwritten).
    """
    check_condition(condition)
    cameras = check_cameras(cameras)
    if width % 2 or height % 2:
        raise ValueError(f"width and height must be even (yuv420p), got {width}x{height}")
    keypoints = condition == "PD" if keypoints is None else bool(keypoints)
    ids = sorted(set(int(i) for i in ids))
    todo = pending_ids(root, task, condition, ids, cameras, depth, keypoints)
    calib = write_rig_calibration(root, cameras, width, height)
    log = log or (lambda _msg: None)
    job = SynthJob(root, task, condition, calib, depth, keypoints, observe, log)
    if len(todo) < len(ids):
        job.log(f"synth {task}/{condition}: {len(ids) - len(todo)} of {len(ids)} complete, skipped")
    if not todo:
        return []
    if jobs > 1 and len(todo) > 1:
        if observe is not None:
            raise ValueError("an observe hook runs in the calling process: synthesize it with jobs=1")
        kw = dict(width=width, height=height, cameras=cameras, depth=depth, keypoints=keypoints,
                  max_tries_per_demo=max_tries_per_demo, log=print if log is not None else None)
        return in_processes(root, task, condition, todo, jobs, kw)  # the calibration is written: no race on it
    env, planner, solver = make_synth_env(task, condition, cameras, width, height)
    written, failed = [], []
    try:
        for demo_id in todo:
            start = time.perf_counter()
            out = synthesize_demo(job, env, planner, solver, demo_id, max_tries_per_demo)
            if out is None:
                failed.append(demo_id)
                job.log(f"{job.where(demo_id)}: FAILED on {max_tries_per_demo} seeds")
                continue
            written.append(demo_id)
            seed, frames = out
            dt = time.perf_counter() - start
            job.log(f"{job.where(demo_id)}: {frames} frames, seed {seed}, {dt:.1f} s")
    finally:
        env.close()
    if failed:
        raise SynthesisError(
            f"oracle failed on every seed for {task}/{condition} demos {format_ids(failed)} "
            f"(wrote {format_ids(written) or 'none'}); raise max_tries_per_demo"
        )
    return written


def in_processes(root, task: str, condition: str, todo: list[int], jobs: int, kw: dict) -> list[int]:
    """`synthesize` of `todo` dealt round-robin to `jobs` spawned processes; the ids written."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    parts = [todo[j::jobs] for j in range(min(jobs, len(todo)))]
    written, failures = [], []
    with ProcessPoolExecutor(len(parts), mp_context=multiprocessing.get_context("spawn"),
                             initializer=die_with_parent, initargs=(os.getpid(),)) as pool:
        futures = [pool.submit(synthesize, root, task, condition, part, **kw) for part in parts]
        for future in futures:  # every part runs to its end before a failure is raised
            try:
                written += future.result()
            except SynthesisError as exc:
                failures.append(str(exc))
            except BrokenProcessPool as exc:  # a process killed: the demos it finished are on disk
                failures.append(f"a rendering process died ({exc}); the demos written are kept: "
                                "run it again to render the rest")
    if failures:
        raise SynthesisError("; ".join(failures))
    return sorted(written)


def die_with_parent(parent: int) -> None:
    """A rendering process ends when the process that started it does (Linux: the kernel's parent
    death signal); else a killed `synth jobs=N` would leave its renderers running on."""
    import ctypes
    import signal
    import sys

    if sys.platform.startswith("linux"):
        ctypes.CDLL(None).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # it died before the signal was set
        os._exit(1)


@dataclass
class SynthJob:
    """Where and what `synthesize_demo` writes: the settings shared by every demo of a call."""

    root: Path | str
    task: str
    condition: str
    calib: dict[str, dict]  # camera -> K, cam_to_world (OpenCV), width, height
    depth: bool
    keypoints: bool
    observe: Observer | None
    log: Callable[[str], None]

    def where(self, demo_id: int) -> str:
        return f"synth {self.task}/{self.condition}/{demo_id:03d}"


def scene_versions(task: str, condition: str) -> dict:
    """The scene versions a stand-in is rendered under; a stand-in from other ones is redone.

    The solver's revision is one of them: the stand-in films the oracle's motions.
    """
    from roboreel.oracles import solver_revision
    from roboreel.tasks import TASKS
    from roboreel.tasks.distractors import DISTRACTOR_VERSION

    out = {"env_version": int(TASKS.get(task).ENV_VERSION), "oracle_revision": solver_revision(task)}
    return out | ({"distractor_version": DISTRACTOR_VERSION} if condition == "WD" else {})


def pending_ids(root, task, condition, ids, cameras, depth, keypoints) -> list[int]:
    """Ids whose demo is incomplete or a stale stand-in; an incomplete real demo is an error."""
    missing = find_missing(root, task, condition, ids, cameras, depth, keypoints)
    for demo_id in missing:
        meta = demo_dir(root, task, condition, demo_id) / "meta.json"
        if meta.is_file() and read_json(meta, "demo meta.json").get("stand_in") is False:
            raise DemoDataError(
                f"{meta.parent} is a real demo lacking {', '.join(missing[demo_id])}; "
                "the stand-in generator never overwrites real data"
            )
    want = scene_versions(task, condition)
    for demo_id in set(ids) - set(missing):
        meta = read_json(demo_dir(root, task, condition, demo_id) / "meta.json", "demo meta.json")
        # Metas from before versions were recorded were made at version 1 of both.
        if meta.get("stand_in", True) and any(meta.get(k, 1) != v for k, v in want.items()):
            missing[int(demo_id)] = ["meta.json (rendered under other scene versions)"]
    return sorted(missing)


def make_synth_env(task: str, condition: str, cameras, width: int, height: int):
    """The task env rendering `cameras` (RGB, depth, segmentation), its planner and oracle."""
    from roboreel.oracles import SOLVERS, PandaPlanner
    from roboreel.tasks import make_env

    solver = SOLVERS.get(task)  # fails early, naming the tasks that have an oracle
    distract = condition == "WD"  # ND and PD are clean
    env = make_env(
        task,
        cameras=cameras,
        camera_width=width,
        camera_height=height,
        distract=distract,
        obs_mode=OBS_MODE,
    )
    env.reset(seed=0)  # the planner reads the robot, which exists after the first reset
    return env, PandaPlanner(env.unwrapped), solver


# ---------------------------------------------------------------------------- calibration
def rig_calibration(cameras: Sequence[str], width: int, height: int) -> dict[str, dict]:
    """K and OpenCV cam_to_world of each camera at this size, from `roboreel.tasks.cameras`.

    The stand-in's egocentric camera is fixed (a head across the table), so unlike the
    real set's head-worn camera it has a pose.
    """
    from roboreel.tasks.cameras import camera_specs, intrinsics, look_at_matrix

    specs = camera_specs()
    out = {}
    for cam in cameras:
        spec = specs[cam]
        if spec.mount:
            raise ValueError(f"camera {cam!r} is mounted on {spec.mount}: not a fixed rig camera")
        out[cam] = {
            "width": int(width),
            "height": int(height),
            "K": intrinsics(width, height, spec.fovy_deg),
            "cam_to_world": look_at_matrix(spec) @ SAPIEN_FROM_OPENCV,
        }
    return out


def write_rig_calibration(root, cameras, width: int, height: int) -> dict[str, dict]:
    """Write (or extend) ``<root>/cameras.json``; returns the calibration of `cameras`.

    Raises:
        ValueError: the root is calibrated at another frame size (one rig per dataset).
    """
    from roboreel.demos.dataset import load_calibration
    from roboreel.demos.writer import write_calibration

    calib = rig_calibration(cameras, width, height)
    path = Path(root) / CALIBRATION
    existing = load_calibration(root) if path.is_file() else {}
    for cam, c in existing.items():
        if (c["width"], c["height"]) != (width, height):
            raise ValueError(
                f"{path} calibrates {cam} at {c['width']}x{c['height']}, not {width}x{height}: "
                "one frame size per dataset root; use another root"
            )
        if cam in calib and not same_camera(c, calib[cam]):
            raise ValueError(f"{path}: {cam} differs from the rig in roboreel/tasks/cameras.py")
    if set(calib) - set(existing):
        write_calibration(root, {**existing, **calib})
    return calib


def same_camera(a: dict, b: dict) -> bool:
    """Whether two calibrations of a camera agree (K and pose)."""
    if a["cam_to_world"] is None or b["cam_to_world"] is None:
        return a["cam_to_world"] is b["cam_to_world"] and np.allclose(a["K"], b["K"])
    return np.allclose(a["K"], b["K"]) and np.allclose(a["cam_to_world"], b["cam_to_world"])


# ---------------------------------------------------------------------------- one demo
def synthesize_demo(job: SynthJob, env, planner, solver, demo_id: int, max_tries: int):
    """Record demo `demo_id`, moving on to the next seed when the oracle fails.

    Returns:
        (seed, num_frames) of the demo written, or None when every try failed.
    """
    from roboreel.seeds import DEMO_SEED_START

    for k in range(max_tries):
        seed = DEMO_SEED_START + demo_id + RETRY_SEED_STRIDE * k
        num_frames = record_demo(job, env, planner, solver, demo_id, seed, k)
        if num_frames:
            return seed, num_frames
    return None


def record_demo(job: SynthJob, env, planner, solver, demo_id: int, seed: int, k: int) -> int:
    """One try: roll out seed `seed` into a `DemoWriter`; returns the frames written, 0 if failed."""
    from roboreel.demos.writer import DemoWriter

    retry = f" (try {k + 1}: the oracle failed on the {k} seeds before)" if k else ""
    source = (
        f"roboreel.demos.synth {SYNTH_VERSION}: oracle rollout rendered from the "
        f"calibrated cameras, seed {seed}{retry}"
    )
    writer = DemoWriter(
        job.root,
        job.task,
        job.condition,
        demo_id,
        fps=FPS,
        cameras=list(job.calib),
        stand_in=True,
        source=source,
        overwrite=True,
    )
    writer.meta |= {"seed": seed, "robot_uids": str(env.unwrapped.robot_uids)} | scene_versions(job.task, job.condition)

    def sink(i: int, obs: dict) -> None:
        writer.add_frame(*frame_images(obs, job.calib, job.depth), t=i / FPS)
        if job.observe is not None:
            job.observe(demo_id, i, obs, env.unwrapped)

    with writer:  # an exception discards the half-written demo
        fresh_scene(env)
        rollout = record_rollout(env, planner, solver, seed, sink, job.keypoints)
        if not rollout.success:
            writer.abort()
            job.log(f"{job.where(demo_id)}: seed {seed} failed ({rollout.reason})")
            return 0
        writer.set_keyframes(*keyframes_from_events(rollout.events, rollout.num_frames))
        if job.keypoints:
            writer.set_keypoints(**keypoint_tracks(rollout, job.calib))
    return rollout.num_frames


def fresh_scene(env) -> None:
    """Rebuild the scene as a new env has it: ManiSkill's construction reset (a reconfigure at
    seed 2022), then `make_synth_env`'s reset. A demo is then a function of its id alone, not of
    the demos its process rendered before, so a split over processes (`jobs=`, the runner's
    stand-ins) writes the same files as one process. Measured without it: stack_cups demo 4
    rendered after demo 3 differed from demo 4 rendered alone (keypoints by up to 0.4 mm, the
    video's bytes too; the same frames and events)."""
    env.reset(seed=MANISKILL_FIRST_SEED, options=dict(reconfigure=True))
    env.reset(seed=0)


def frame_images(obs: dict, calib: dict, depth: bool):
    """(rgb, depth) dicts of one observation: uint8 RGB and depth in metres (0: none)."""
    rgb, dep = {}, {}
    for cam in calib:
        data = obs["sensor_data"][f"{cam}_camera"]
        rgb[cam] = data["rgb"][0].cpu().numpy()
        if depth:
            # ManiSkill's depth is int16 millimetres along the optical axis.
            dep[cam] = data["depth"][0, ..., 0].cpu().numpy().astype(np.float32) / 1000.0
    return rgb, dep


# ---------------------------------------------------------------------------- the rollout
def record_rollout(env, planner, solver, seed: int, sink, keypoints: bool) -> Rollout:
    """Run the oracle from the episode of `seed`, handing every frame to `sink(i, obs)`.

    Frame 0 is the reset observation, frame ``i`` the one after the ``i``-th step. The
    rollout stops at the first success (as the evaluation does) and then holds the last
    action for `HOLD_FRAMES` steps.
    """
    from roboreel.oracles import OracleFailure
    from roboreel.tasks.base import LayoutError

    out = Rollout()
    try:
        obs, _ = env.reset(seed=seed)
    except LayoutError as exc:  # no valid layout for this seed: the caller tries the next one
        out.reason = f"layout: {exc}"
        return out
    base = env.unwrapped
    events = EventTracker(base)

    def record(obs, action=None):
        sink(out.num_frames, obs)
        events.update(out.num_frames, action)
        if keypoints:
            out.names, out.kinds, points = keypoints_now(base)
            out.points_3d.append(points)
        out.num_frames += 1

    record(obs)
    gen, action, truncated = solver(base, planner), None, False
    try:
        for chunk in gen:
            for action in chunk:
                obs, _, _, truncated, info = env.step(action)
                record(obs, action)
                out.success = bool(info["success"])
                if out.success or truncated:
                    break
            if out.success or truncated:
                break
            events.subgoal(out.num_frames - 1)
    except OracleFailure as exc:
        out.reason = f"oracle failure: {exc}"
    finally:
        gen.close()
    if not out.success:
        out.reason = out.reason or ("time limit" if truncated else "oracle ended without success")
        return out
    events.add(out.num_frames - 1, "success")
    for _ in range(HOLD_FRAMES):
        obs, *_ = env.step(action)
        record(obs, action)
    out.events = events.events
    return out


class EventTracker:
    """Ground-truth events: gripper commands, grasps of task objects, sub-goals.

    * ``gripper_close`` / ``gripper_open``: the gripper action (column 7) changes sign;
      the event is the first frame rendered after the new command.
    * ``grasp:<object>`` / ``release:<object>``: ``agent.is_grasping`` of a task object
      that is an Actor turns true / false.
    * ``subgoal:<n>``: the frame where the oracle's n-th chunk (phase) ends;
      ``success``: the first frame the env reports success.
    """

    def __init__(self, env):
        from mani_skill.utils.structs import Actor

        self.env = env
        self.actors = {
            k: b.entity for k, b in env.task_objects.items() if isinstance(b.entity, Actor)
        }
        self.closed = False  # every episode starts with the gripper open
        self.grasped = dict.fromkeys(self.actors, False)
        self.events: list[dict] = []
        self.subgoals = 0

    def add(self, frame: int, event: str) -> None:
        self.events.append({"frame": int(frame), "event": event})

    def subgoal(self, frame: int) -> None:
        """The oracle's current chunk ended at `frame`."""
        self.subgoals += 1
        self.add(frame, f"subgoal:{self.subgoals}")

    def update(self, frame: int, action: np.ndarray | None) -> None:
        """Record the events seen in `frame`, rendered after `action` (None at reset)."""
        if action is not None and (float(action[7]) < 0) != self.closed:
            self.closed = not self.closed
            self.add(frame, "gripper_close" if self.closed else "gripper_open")
        from roboreel.tasks.robot import held_contacts

        agent = self.env.agent
        with held_contacts(agent):  # one contact read for all the objects
            now = {key: bool(agent.is_grasping(actor)[0]) for key, actor in self.actors.items()}
        for key, grasped in now.items():
            if grasped != self.grasped[key]:
                self.grasped[key] = grasped
                self.add(frame, f"{'grasp' if grasped else 'release'}:{key}")


def keyframes_from_events(events: list[dict], num_frames: int):
    """(keyframes, source, events) for `DemoWriter.set_keyframes`: the event frames plus the
    first and last frame (as in the layout's example)."""
    frames = {0, num_frames - 1, *(e["frame"] for e in events)}
    return sorted(frames), "ground_truth", events


# ---------------------------------------------------------------------------- keypoints
def keypoints_now(env) -> tuple[list[str], list[str], np.ndarray]:
    """The current keypoints: names, kinds ("hand"/"object") and (K, 3) world positions.

    Hand: the TCP and the two fingertip pads. Objects (each task object): its centre and
    its top centre (centre + half height along the object's own z axis); an articulation
    adds the origin of each link moved by an active joint.
    """
    frames = keypoint_frames(env)
    points = [_pose(body).p if local is None else _transform(_pose(body), local) for _, _, body, local in frames]
    return [f[0] for f in frames], [f[1] for f in frames], np.asarray(points, dtype=np.float32).reshape(-1, 3)


def keypoint_frames(env) -> list[tuple[str, str, object, tuple | None]]:
    """What `keypoints_now` reads: (name, kind, the actor or link it rides on, its offset in that
    body's frame, or None for the body's origin)."""
    robot = env.agent.robot
    frames = [("tcp", "hand", env.agent.tcp, None)]
    frames += [(name, "hand", robot.links_map[link], offset) for name, (link, offset) in FINGERTIPS.items()]
    for key, built in env.task_objects.items():
        entity = built.entity
        root = getattr(entity, "root", entity)  # an Articulation's root link, or the Actor
        frames += [(f"{key}_centre", "object", root, None),
                   (f"{key}_top", "object", root, (0.0, 0.0, built.spec.half_size[2]))]
        frames += [(f"{key}_{joint.child_link.name}", "object", joint.child_link, None)
                   for joint in getattr(entity, "active_joints", [])]
    return frames


def keypoints_batch(env, env_idx) -> np.ndarray:
    """`keypoints_now`'s points for sub-envs `env_idx` of a batched (GPU) env: (B, K, 3) float32,
    from ManiSkill's batched poses (float32 on the device, where `keypoints_now` composes poses in
    SAPIEN on the host: the same points to float32 rounding, tested)."""
    import torch

    idx = torch.as_tensor(np.asarray(env_idx), device=env.device)
    points = []
    for _, _, body, local in keypoint_frames(env):
        m = body.pose.to_transformation_matrix()[idx]  # (B, 4, 4)
        if local is None:
            points.append(m[:, :3, 3])
        else:
            offset = torch.as_tensor(local, dtype=m.dtype, device=m.device)
            points.append(m[:, :3, :3] @ offset + m[:, :3, 3])
    return torch.stack(points, 1).cpu().numpy().astype(np.float32)


def _pose(struct):
    """The sapien.Pose of a single-env ManiSkill actor or link."""
    return struct.pose.sp


def _transform(pose, local) -> np.ndarray:
    """World position of a point given in the frame of `pose`."""
    return pose.to_transformation_matrix()[:3, :3] @ np.asarray(local, dtype=float) + pose.p


def keypoint_tracks(rollout: Rollout, calib: dict[str, dict]) -> dict:
    """Keyword arguments of `DemoWriter.set_keypoints`: 3-D tracks, 2-D projections, visibility.

    Pixels come from `roboreel.tasks.cameras.project` (checked against SAPIEN's own camera
    matrices by the tests). A keypoint is visible in a camera when it lies in front of it
    and projects inside the image; occlusion is not modelled.
    """
    from roboreel.tasks.cameras import project

    p3 = np.stack(rollout.points_3d).astype(np.float32)  # (T, K, 3)
    flat = p3.reshape(-1, 3).astype(np.float64)
    points_2d, visible = {}, {}
    for cam, c in calib.items():
        cv_to_world = np.asarray(c["cam_to_world"])
        z = (flat - cv_to_world[:3, 3]) @ cv_to_world[:3, 2]  # depth along the optical axis
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = project(flat, cv_to_world @ SAPIEN_FROM_OPENCV.T, c["K"])
        x, y = uv[:, 0], uv[:, 1]
        inside = (x >= 0) & (x < c["width"]) & (y >= 0) & (y < c["height"])
        points_2d[cam] = uv.reshape(*p3.shape[:2], 2).astype(np.float32)
        visible[cam] = ((z > 1e-6) & inside).reshape(p3.shape[:2])
    return dict(
        points_3d=p3, names=rollout.names, points_2d=points_2d, visible=visible, kinds=rollout.kinds
    )
