"""SLURM: this process's job and another job's state as `squeue` tells it (the run-file lock's
questions), and through submitit a preview of what `hydra/launcher=slurm` would submit, submitting nothing.

    python -m roboreel.slurm dryrun -- suite=ND policy=oracle task=pick_cube
    python -m roboreel.slurm dryrun -- suite=ND policy=oracle,random hydra.launcher.partition=gpu

The overrides are those of `python run.py -m ...`. They are composed and swept as Hydra
would (conf/config.yaml, the suite's sweep, hydra/launcher=slurm unless another launcher is
named), and the batch script is written by submitit's own `SlurmExecutor`, given the
parameters `SlurmLauncher.launch` would give it: one array task per Hydra job, i.e. one
per evaluation run. The array's task list (index: the job's overrides) follows the script.
Paths hold the dry run's time (`hydra.sweep.dir`); pass `hydra.sweep.dir=...` to both to match.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"
BASIC_SWEEPER = "hydra._internal.core_plugins.basic_sweeper.BasicSweeper"
# squeue states in which a job's processes may still be writing (everything else:
# ended, or pending, i.e. waiting to start again with none of its processes alive).
SLURM_ACTIVE_STATES = frozenset({"RUNNING", "COMPLETING", "CONFIGURING", "SUSPENDED", "STOPPED", "SIGNALING",
                                 "RESIZING", "STAGE_OUT", "REQUEUED", "REQUEUE_FED", "REQUEUE_HOLD"})


def slurm_identity(environ=None) -> dict | None:
    """This process's SLURM job (job id, array job / task, restart count), or None outside SLURM."""
    env = os.environ if environ is None else environ
    if not env.get("SLURM_JOB_ID"):
        return None
    return dict(job_id=env["SLURM_JOB_ID"], array_job_id=env.get("SLURM_ARRAY_JOB_ID"),
                array_task_id=env.get("SLURM_ARRAY_TASK_ID"),
                restart_count=int(env.get("SLURM_RESTART_COUNT") or 0))


def same_slurm_job(a: dict | None, b: dict | None) -> bool:
    """Whether two SLURM identities name one job (incarnations of it may differ)."""
    if not a or not b:
        return False
    if a.get("job_id") and a.get("job_id") == b.get("job_id"):
        return True
    array = ("array_job_id", "array_task_id")
    return all(a.get(k) is not None and a.get(k) == b.get(k) for k in array)


def slurm_job_state(job_id: str, timeout: float = 10.0) -> str | None:
    """The job's state as `squeue` reports it; "GONE" when SLURM no longer knows it; None when
    it cannot be told (no squeue here, the controller unreachable)."""
    if shutil.which("squeue") is None:
        return None
    try:
        out = subprocess.run(["squeue", "-h", "--states=all", "-j", str(job_id), "-o", "%T"],
                             capture_output=True, text=True, timeout=timeout)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if out.returncode == 0:
        states = out.stdout.split()
        return states[0] if states else "GONE"
    return "GONE" if "invalid job id" in out.stderr.lower() else None


def sweep_jobs(overrides: list[str]) -> tuple[DictConfig, list[list[list[str]]]]:
    """The multirun config and its jobs' overrides, in batches, as `run.py -m <overrides>` makes them.

    Raises:
        ValueError: the config names a sweeper other than Hydra's basic one (its jobs are
            only known while it runs).
    """
    from hydra import initialize_config_dir
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.types import RunMode

    from roboreel.config import register_configs

    register_configs()
    overrides = [o for o in overrides if o not in ("-m", "--multirun")]
    if not any(o.lstrip("+~").startswith("hydra/launcher=") for o in overrides):
        overrides.append("hydra/launcher=slurm")
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name="run"):
        hydra = GlobalHydra.instance().hydra
        # The compose API's multirun mode: sweep overrides (a,b) are legal and left to the sweeper.
        cfg = hydra.compose_config("config", overrides, run_mode=RunMode.MULTIRUN, with_log_configuration=False)
        if cfg.hydra.sweeper._target_ != BASIC_SWEEPER:
            raise ValueError(f"dryrun expands Hydra's basic sweeper only, not {cfg.hydra.sweeper._target_}")
        # What BasicSweeper.sweep does: the config's sweep params, then the command line's.
        params = OmegaConf.to_container(cfg.hydra.sweeper.params, resolve=True) or {}
        args = [f"{k}={v}" for k, v in params.items()] + list(cfg.hydra.overrides.task)
        parsed = OverridesParser.create(config_loader=hydra.config_loader).parse_overrides(args)
        batches = BasicSweeper.split_arguments(parsed, cfg.hydra.sweeper.max_batch_size)
    GlobalHydra.instance().clear()
    return cfg, batches


def sbatch_script(launcher: DictConfig, n_jobs: int) -> str:
    """The batch script `SlurmLauncher` would submit for `n_jobs` jobs (an array when more than one).

    Args:
        launcher: the composed `hydra.launcher` node (hydra/launcher=slurm or submitit_slurm).
        n_jobs: how many Hydra jobs the launch holds.
    """
    from hydra_plugins.hydra_submitit_launcher.config import BaseQueueConf
    from submitit.slurm.slurm import SlurmExecutor

    class ScriptWriter(SlurmExecutor):
        """submitit's SlurmExecutor, built where there is no srun; it only writes scripts."""

        @classmethod
        def affinity(cls) -> int:
            return 1

    # As SlurmLauncher.launch: the shared (BaseQueueConf) names are translated, the rest are
    # SlurmExecutor's own; None means unset, as in submitit's AutoExecutor.
    params = {k: v for k, v in OmegaConf.to_container(launcher, resolve=True).items() if k != "_target_"}
    writer = ScriptWriter(params.pop("submitit_folder"), max_num_timeout=params.pop("max_num_timeout", 0))
    shared = set(OmegaConf.structured(BaseQueueConf).keys())
    given = {k: v for k, v in params.items() if v is not None}
    writer.update_parameters(**writer._convert_parameters({k: v for k, v in given.items() if k in shared}),
                             **{k: v for k, v in given.items() if k not in shared})
    if n_jobs > 1:  # SlurmExecutor._internal_process_submissions submits several jobs as one array
        writer.parameters["map_count"] = n_jobs
    return writer._make_submission_file_text(writer._submitit_command_str, uid="dryrun")


def dryrun(overrides: list[str]) -> str:
    """Every sbatch script `python run.py -m <overrides>` would submit, each followed by its task list."""
    cfg, batches = sweep_jobs(overrides)
    if not cfg.hydra.launcher._target_.endswith("SlurmLauncher"):
        raise ValueError(f"hydra/launcher is {cfg.hydra.launcher._target_}, not a SLURM launcher")
    out = []
    for batch in batches:
        tasks = [f"#   {i}: {' '.join(job)}" for i, job in enumerate(batch)]
        out += [sbatch_script(cfg.hydra.launcher, len(batch)),
                f"# dry run, nothing submitted: {len(batch)} job(s), one per evaluation run (array index: overrides)",
                *tasks, ""]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    """`python -m roboreel.slurm dryrun -- <run.py -m overrides>`."""
    parser = argparse.ArgumentParser(prog="python -m roboreel.slurm", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    dry = sub.add_parser("dryrun", help="print the sbatch script hydra/launcher=slurm would submit; submit nothing")
    dry.add_argument("overrides", nargs=argparse.REMAINDER, help="run.py -m's overrides, after --")
    args = parser.parse_args(argv)
    overrides = args.overrides[1:] if args.overrides[:1] == ["--"] else args.overrides
    print(dryrun(overrides))
    return 0


if __name__ == "__main__":
    sys.exit(main())
