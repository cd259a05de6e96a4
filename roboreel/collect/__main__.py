"""Paired robot data from the command line.

    python -m roboreel.collect task=pick_cube distract=false n=100 [width=512 height=512] [out=<dir>]
                               [cameras=front,hand] [depth=true]
        records successful oracle trajectories (resumable: run it again to go on).
    python -m roboreel.collect export <collected dir> <lerobot root> [repo_id=roboreel/<task>-<cond>]
                                      [max_episodes=N]
        writes them (or the first N) into a new local LeRobot dataset (needs the optional lerobot extra).
    python -m roboreel.collect stats [root=<data.root>] [out=results/data]
        the collected data's lengths beside the paper's (robot_data.csv / .md).
    python -m roboreel.collect replay <episode>/trajectory.h5 [ManiSkill replay_trajectory args]
        ManiSkill's own replay (obs-mode / control-mode conversion, videos) with the tasks
        registered, e.g. --use-env-states, -o rgb, --save-traj, -c pd_ee_delta_pose.
"""

from __future__ import annotations

import sys

from roboreel.cli import parse_key_values

COLLECT_KEYS = {"task": str, "distract": "bool", "n": int, "width": int, "height": int, "out": str,
                "max_attempts": int, "depth": "bool", "cameras": lambda v: tuple(c for c in v.split(",") if c)}
EXPORT_KEYS = {"repo_id": str, "max_episodes": int}


def parse_options(args: list[str], keys: dict) -> dict:
    """``key=value`` arguments, typed by `keys`."""
    return parse_key_values(args, keys, __doc__)


def replay(args: list[str]) -> None:
    """ManiSkill's replay_trajectory on a collected HDF5, after registering the tasks."""
    from pathlib import Path

    from mani_skill.trajectory import replay_trajectory

    import roboreel.tasks  # noqa: F401  (registers the RoboReel envs with gymnasium)
    from roboreel.collect.record import portable_reset_kwargs

    paths = [a for a in args if a.endswith(".h5")]
    if len(paths) != 1:
        raise SystemExit(f"replay takes one trajectory.h5 (got {paths or 'none'})\n{__doc__}")
    portable_reset_kwargs(Path(paths[0]).with_suffix(".json"))  # folders collected before the fix
    rest = [a for a in args if a != paths[0]]
    replay_trajectory.main(replay_trajectory.parse_args(["--traj-path", paths[0], *rest]))


def main(argv: list[str]) -> None:
    """Dispatch to `collect` or, with ``export`` first, to `export_lerobot`."""
    if argv and argv[0] == "stats":
        from roboreel.collect.dataset_stats import write_stats

        opts = parse_options(argv[1:], {"root": str, "out": str})
        print(f"written {write_stats(opts.get('root'), opts.get('out', 'results/data'))}")
        return
    if argv and argv[0] == "replay":
        replay(argv[1:])
        return
    if argv and argv[0] == "export":
        positional = [a for a in argv[1:] if "=" not in a]
        if len(positional) != 2:
            raise SystemExit(__doc__)
        from roboreel.collect.lerobot_export import export_lerobot

        opts = parse_options([a for a in argv[1:] if "=" in a], EXPORT_KEYS)
        print(f"LeRobot dataset written to {export_lerobot(*positional, **opts)}")
        return
    opts = parse_options(argv, COLLECT_KEYS)
    if "task" not in opts:
        raise SystemExit(f"task=<id> is required\n{__doc__}")
    from roboreel.collect.record import collect

    collect(opts.pop("task"), **opts)


if __name__ == "__main__":
    main(sys.argv[1:])
