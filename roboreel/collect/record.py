"""Recording oracle trajectories: resumable, success-filtered, one atomic folder per episode.

For seeds ``TRAIN_SEED_START`` (+ ``DISTRACT_SEED_OFFSET`` with distractors) upward, each
attempt starts exactly as an evaluation episode does (reset, settle, snapshot, restore;
see `roboreel.banks.build`), then runs the task's oracle through its whole plan with
ManiSkill's `RecordEpisode` on the env. Only a trajectory whose final `evaluate()` says
success is kept. An episode is written into a dot folder and renamed into place when
complete, so a killed run loses at most the episode in flight; running the same command
again counts what is on disk and goes on from the seed after the last one tried.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from roboreel.seeds import TRAIN_SEED_START
from roboreel.tasks.proprio import proprio_state

CAMERAS = ("front", "hand", "left", "overhead", "right")
FPS = 30  # the tasks' control frequency: one video frame per control step
DISTRACT_SEED_OFFSET = 100_000  # WD seeds start here above TRAIN_SEED_START (disjoint from ND)
COLLECT_VERSION = "0.1.0"
EPISODE_PREFIX = "episode_"
REJECTED = "rejected.jsonl"
TRAJECTORY = "trajectory"  # RecordEpisode writes trajectory.h5 and trajectory.json


def data_root() -> Path:
    """``$ROBOREEL_DATA`` or ``~/.cache/roboreel/data`` (the config's `data.root` default)."""
    return Path(os.environ.get("ROBOREEL_DATA", "~/.cache/roboreel/data")).expanduser()


def condition_of(distract: bool) -> str:
    """The suite label of a condition: WD with distractors, ND without."""
    return "WD" if distract else "ND"


def default_out_dir(task: str, distract: bool) -> Path:
    """Where `collect` writes by default: ``<data.root>/robot/<task>/<ND|WD>``."""
    return data_root() / "robot" / task / condition_of(distract)


def episode_dirs(out: Path) -> list[Path]:
    """The complete episodes in `out`, in order (in-flight dot folders are not among them)."""
    if not out.is_dir():
        return []
    return sorted(p for p in out.iterdir() if p.name.startswith(EPISODE_PREFIX) and p.is_dir())


def read_meta(episode: Path) -> dict:
    """An episode's meta.json."""
    return json.loads((episode / "meta.json").read_text())


class FrameTap(gym.Wrapper):
    """Sits under `RecordEpisode`: streams camera frames to MP4, adds the 36-d proprio.

    The images are taken out of the observation once encoded, so RecordEpisode's HDF5
    holds everything but them. `close()` leaves the env open: it outlives each episode's
    recorder (RecordEpisode.close closes the env it wraps).

    Args:
        env: the task env (obs_mode with rgb, the cameras of `videos`).
        videos: camera -> open `roboreel.demos.writer.VideoStream`.
    """

    def __init__(self, env: gym.Env, videos: dict, depth: bool = False):
        super().__init__(env)
        self.videos = videos
        self.depth: dict[str, list] | None = {cam: [] for cam in videos} if depth else None
        self.prev_action = np.zeros(8, dtype=np.float32)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        # As the evaluation's rollout loop does: before any step the "previous action" is
        # the current arm pose with the gripper open.
        qpos = self.env.unwrapped.agent.robot.get_qpos()[0, :7].cpu().numpy()
        self.prev_action = np.hstack([qpos, 1.0]).astype(np.float32)
        return self._tap(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.prev_action = np.asarray(action, dtype=np.float32).reshape(8)
        return self._tap(obs), reward, terminated, truncated, info

    def _tap(self, obs: dict) -> dict:
        for cam, video in self.videos.items():
            video.add(obs["sensor_data"][f"{cam}_camera"]["rgb"][0].cpu().numpy())
            if self.depth is not None:  # ManiSkill's depth: int16 millimetres along the optical axis
                mm = obs["sensor_data"][f"{cam}_camera"]["depth"][0, ..., 0].cpu().numpy()
                self.depth[cam].append(np.clip(mm, 0, None).astype(np.uint16))
        out = {k: v for k, v in obs.items() if k != "sensor_data"}
        proprio = proprio_state(self.env.unwrapped.agent, self.prev_action)
        out["proprio"] = torch.from_numpy(proprio)[None]
        return out

    def write_depth(self, folder: Path) -> None:
        """Each camera's depth stack, as the demos store it: ``<cam>_depth.npz``, uint16 mm."""
        from roboreel.demos.layout import depth_name

        for cam, frames in (self.depth or {}).items():
            np.savez_compressed(folder / depth_name(cam), depth=np.stack(frames))

    def close(self) -> None:
        """Deliberately a no-op (see the class docstring)."""


def make_collect_env(task: str, distract: bool, width: int, height: int, cameras: Sequence[str],
                     depth: bool = False):
    """The task env rendering `cameras` in RGB (and depth) at width x height."""
    from roboreel.tasks import make_env

    return make_env(task, cameras=cameras, camera_width=width, camera_height=height,
                    distract=distract, obs_mode="rgb+depth" if depth else "rgb")


def settled_start(env, seed: int):
    """Reset with `seed`, let the scene settle and snapshot it, as the bank builder does."""
    from roboreel.banks.build import settle, snapshot

    env.reset(seed=seed, options=dict(reconfigure=True))
    settle(env)
    return snapshot(env, seed)


def record_episode(env, solver, seed: int, folder: Path, cameras: Sequence[str], depth: bool = False) -> dict:
    """One attempt: the oracle from seed's settled start, recorded into `folder`.

    Returns:
        run_solver's summary: success, steps and a failure reason.
    """
    from mani_skill.utils.wrappers import RecordEpisode

    from roboreel.banks.bank import restore
    from roboreel.demos.writer import VideoStream, pick_codec
    from roboreel.oracles import PandaPlanner, run_solver

    entry = settled_start(env, seed)
    w, h = env.unwrapped.camera_size
    codec = pick_codec()
    videos = {cam: VideoStream(folder / f"{cam}.mp4", w, h, FPS, codec, crf=18) for cam in cameras}
    tap = FrameTap(env, videos, depth)
    rec = RecordEpisode(tap, str(folder), trajectory_name=TRAJECTORY,
                        save_video=False, save_on_reset=False, source_type="motionplanning",
                        source_desc=f"roboreel oracle ({env.unwrapped.TASK_ID}), full plan")
    try:
        # Through the recorder, so its first state and observation are the settled start.
        restore(rec, entry)
        # The planner reads the rebuilt scene, so it is made after the restore.
        result = run_solver(rec, solver, PandaPlanner(env.unwrapped), stop_on_success=False)
        if result["success"]:
            rec.flush_trajectory()
    finally:
        rec.close()
        for video in videos.values():
            video.close()
    if result["success"]:
        portable_reset_kwargs(folder / f"{TRAJECTORY}.json")
        tap.write_depth(folder)
    return result


def portable_reset_kwargs(json_path: Path) -> bool:
    """Make a trajectory.json replayable by ManiSkill's own tools; True if it changed.

    RecordEpisode stores the exact-restore option (`reset_to_env_states`) in the JSON as
    nested lists, and `mani_skill.trajectory.replay_trajectory` hands it back to
    `set_sim_state`, which wants tensors ("'list' object has no attribute 'shape'"). The
    same state is row 0 of the HDF5's ``env_states``, which the replay restores itself
    (and our readers use), so the option is dropped and the episode says where it went.
    """
    doc = json.loads(json_path.read_text())
    changed = False
    for episode in doc.get("episodes", []):
        options = episode.get("reset_kwargs", {}).get("options", {})
        if options.pop("reset_to_env_states", None) is not None:
            episode["start_state"] = "env_states row 0 of the trajectory's HDF5"
            changed = True
    if changed:
        tmp = json_path.with_name(f".{json_path.name}.tmp")
        tmp.write_text(json.dumps(doc, indent=2))
        os.replace(tmp, json_path)
    return changed


def first_seed(distract: bool) -> int:
    """The first seed of a condition's training data."""
    return TRAIN_SEED_START + (DISTRACT_SEED_OFFSET if distract else 0)


def resume_point(out: Path, distract: bool) -> tuple[int, int, int]:
    """(episodes on disk, next episode index, next seed).

    The next seed comes after every seed kept or rejected so far; the next index after the
    last episode's (so a deleted episode in the middle is never overwritten).
    """
    episodes = episode_dirs(out)
    tried = [read_meta(p)["seed"] for p in episodes]
    if (out / REJECTED).is_file():
        tried += [json.loads(line)["seed"] for line in (out / REJECTED).read_text().splitlines() if line]
    index = int(episodes[-1].name[len(EPISODE_PREFIX):]) + 1 if episodes else 0
    return len(episodes), index, max(tried, default=first_seed(distract) - 1) + 1


def check_settings(out: Path, settings: dict) -> None:
    """Refuse to extend a folder recorded with other settings (one format per folder)."""
    episodes = episode_dirs(out)
    if not episodes:
        return
    meta = {"depth": False, **read_meta(episodes[0])}  # folders from before depth had none
    differ = {k: (meta.get(k), v) for k, v in settings.items() if meta.get(k) != v}
    if differ:
        found = ", ".join(f"{k}={a} (asked {b})" for k, (a, b) in differ.items())
        raise ValueError(f"{out} holds episodes recorded with {found}: use another out= folder")


def clear_stale(out: Path) -> None:
    """Remove the dot folders a killed run left behind (episodes that never completed)."""
    for p in out.glob(f".tmp-{EPISODE_PREFIX}*"):
        shutil.rmtree(p, ignore_errors=True)


def commit_episode(tmp: Path, out: Path, index: int, meta: dict) -> Path:
    """Write meta.json into the finished dot folder and rename it into place."""
    (tmp / "meta.json").write_text(json.dumps(meta, indent=2) + "\n")
    tmp.chmod(0o755)  # mkdtemp makes it private; the renamed episode must be readable
    final = out / f"{EPISODE_PREFIX}{index:06d}"
    os.replace(tmp, final)
    return final


def reject(out: Path, seed: int, reason: str | None) -> None:
    """Remember a seed the oracle failed on, so a resumed run does not try it again."""
    with open(out / REJECTED, "a") as f:
        f.write(json.dumps({"seed": seed, "reason": reason}) + "\n")



def collect(task: str, distract: bool = False, n: int = 100, width: int = 512, height: int = 512,
            out: str | Path | None = None, cameras: Sequence[str] = CAMERAS,
            max_attempts: int | None = None, log: Callable[[str], None] | None = print,
            depth: bool = False) -> Path:
    """Grow the collected folder of (task, condition) to `n` successful trajectories.

    Args:
        task: task id; it needs an oracle solver.
        distract: record the distracted condition (WD) instead of the clean one (ND).
        n: trajectories wanted in the folder (those already there count).
        width, height: camera resolution (even numbers: the MP4s are yuv420p).
        out: the folder; defaults to `default_out_dir(task, distract)`.
        cameras: cameras to write an MP4 for.
        max_attempts: seeds to try in this call at most (default 5 n).
        log: where the one line per episode goes (None: silent).
        depth: also write each camera's depth (``<cam>_depth.npz``, uint16 mm, as the demos).

    Returns:
        The folder.

    Raises:
        RuntimeError: the attempts ran out before `n` trajectories were kept.
    """
    from roboreel.oracles import SOLVERS

    if width % 2 or height % 2:
        raise ValueError(f"width and height must be even (yuv420p), got {width}x{height}")
    log = log or (lambda _msg: None)
    out = Path(out).expanduser() if out else default_out_dir(task, distract)
    out.mkdir(parents=True, exist_ok=True)
    settings = dict(task=task, condition=condition_of(distract), width=width, height=height,
                    cameras=list(cameras), fps=FPS, depth=bool(depth))
    check_settings(out, settings)
    clear_stale(out)
    have, index, seed = resume_point(out, distract)
    where = f"collect {task}/{settings['condition']}"
    if have >= n:
        log(f"{where}: {have} of {n} trajectories on disk, nothing to do")
        return out
    log(f"{where}: {have} of {n} on disk, resuming at seed {seed} -> {out}")
    solver = SOLVERS.get(task)  # fails early, naming the tasks that have an oracle
    env = make_collect_env(task, distract, width, height, cameras, depth)
    try:
        attempts, limit = 0, max_attempts or 5 * n
        while have < n and attempts < limit:
            kept = _attempt(env, solver, seed, out, index, settings, log, where)
            have, index, seed, attempts = have + kept, index + kept, seed + 1, attempts + 1
    finally:
        env.close()
    if have < n:
        raise RuntimeError(f"{where}: {have} of {n} trajectories after {attempts} attempts "
                           f"(next seed {seed}); run again to go on")
    return out


def _attempt(env, solver, seed: int, out: Path, index: int, settings: dict, log, where) -> int:
    """Record seed `seed` as episode `index`; 1 if it was kept, 0 if the oracle failed."""
    start = time.perf_counter()
    tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{EPISODE_PREFIX}{index:06d}-", dir=out))
    from roboreel.tasks.base import LayoutError

    try:
        result = record_episode(env, solver, seed, tmp, settings["cameras"], settings["depth"])
    except LayoutError as exc:  # no valid layout for this seed: rejected like an unsolved one
        result = dict(success=False, reason=f"layout: {exc}")
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    seconds = time.perf_counter() - start
    if not result["success"]:
        shutil.rmtree(tmp, ignore_errors=True)
        reject(out, seed, result["reason"] or "not solved at the end of the plan")
        log(f"{where} seed {seed}: failed ({result['reason'] or 'not solved'}), {seconds:.1f} s")
        return 0
    meta = dict(settings, seed=seed, steps=result["steps"], seconds=round(seconds, 2),
                distractors=list(getattr(env.unwrapped, "distractor_names", [])),
                robot_uids=str(env.unwrapped.robot_uids), source=f"roboreel.collect {COLLECT_VERSION}")
    final = commit_episode(tmp, out, index, meta)
    log(f"{where} {final.name}: seed {seed}, {result['steps']} steps, {seconds:.1f} s")
    return 1
