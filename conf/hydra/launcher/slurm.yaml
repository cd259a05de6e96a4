# hydra/launcher=slurm: each Hydra job (one evaluation run) is one task of a SLURM job array,
# submitted by submitit. Every field is settable on the command line
# (hydra.launcher.partition=gpu) or by environment (ROBOREEL_SLURM_*); null leaves the
# cluster's default. A preempted or timed-out job is requeued (submitit checkpoints it and
# calls scontrol requeue) and simply runs again: its run file resumes (finished rollouts are
# not redone) and the run-file lock lets the requeued job take over wherever it lands.
# Preview the script: python -m roboreel.slurm dryrun -- <the overrides of run.py -m>
defaults:
  - submitit_slurm
  - _self_

partition: ${oc.env:ROBOREEL_SLURM_PARTITION,null}
account: ${oc.env:ROBOREEL_SLURM_ACCOUNT,null}
qos: ${oc.env:ROBOREEL_SLURM_QOS,null}
gres: ${oc.env:ROBOREEL_SLURM_GRES,null}                    # e.g. gpu:1 for eval.executor=gpu
gpus_per_task: ${oc.env:ROBOREEL_SLURM_GPUS_PER_TASK,null}  # or this, where the cluster takes it
cpus_per_task: ${oc.env:ROBOREEL_SLURM_CPUS_PER_TASK,2}     # the job, plus eval.workers if used
mem_gb: ${oc.env:ROBOREEL_SLURM_MEM_GB,8}
timeout_min: ${oc.env:ROBOREEL_SLURM_TIMEOUT_MIN,120}       # one run: 20 rollouts
array_parallelism: ${oc.env:ROBOREEL_SLURM_ARRAY_PARALLELISM,256}
max_num_timeout: ${oc.env:ROBOREEL_SLURM_MAX_NUM_TIMEOUT,3}  # requeues after a timeout (a run resumes)
name: roboreel
additional_parameters:
  requeue: true     # SLURM may requeue the job itself too (node failure, preemption)
setup:              # run by the batch script before srun (a compute node may lack the login node's dirs)
  - export XDG_RUNTIME_DIR=/tmp/roboreel-xdg-$USER MS_SKIP_ASSET_DOWNLOAD_PROMPT=1 HF_HUB_OFFLINE=1
  - mkdir -p $XDG_RUNTIME_DIR
