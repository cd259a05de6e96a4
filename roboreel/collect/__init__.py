"""Paired robot data: oracle trajectories recorded for training, and their LeRobot export.

`python -m roboreel.collect task=pick_cube distract=false n=100` records successful oracle
trajectories (SPEC section 3) with ManiSkill's `RecordEpisode`, one folder per episode,
under ``<data.root>/robot/<task>/<ND|WD>/`` (data.root: ``$ROBOREEL_DATA`` or
``~/.cache/roboreel/data``). `python -m roboreel.collect export <collected> <lerobot root>`
turns such a folder into a local LeRobot dataset (needs the optional ``lerobot`` extra).

On-disk format of a collected folder::

    episode_000000/
        trajectory.h5     RecordEpisode's HDF5, one group ``traj_0``:
                            actions (T, 8) float32   absolute pd_joint_pos targets
                            obs/agent/{qpos,qvel}, obs/extra/tcp_pose,
                            obs/sensor_param/<cam>_camera/*  (T+1, ...)
                            obs/proprio (T+1, 36)    `roboreel.tasks.proprio` layout
                            env_states/{actors,articulations}/<name> (T+1, D)
                            success, terminated, truncated, rewards (T,)
        trajectory.json   RecordEpisode's metadata: env id and kwargs, reset kwargs
                          (seed and the settled start state, so replay is exact)
        <cam>.mp4         front, hand, left, overhead, right: T+1 frames at 30 fps
                          (frame t is the observation before action t)
        <cam>_depth.npz   with depth=true: key "depth", (T+1, H, W) uint16 millimetres
                          (the demos' format; UniSkill's skill encoder reads it)
        meta.json         task, condition, seed, steps, cameras, size, depth, seconds
    rejected.jsonl        seeds the oracle failed on (one JSON line each)

The images live only in the MP4s: in the HDF5 they would take about 0.5 GB per
trajectory at 512x512 and five cameras.
"""

from roboreel.collect.record import CAMERAS, FPS, collect, default_out_dir

__all__ = ["CAMERAS", "FPS", "collect", "default_out_dir"]
