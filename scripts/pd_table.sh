#!/usr/bin/env bash
# The PD table's PointPolicy row on this machine (issue 14): the tiny preset trained on the 100
# stand-in PD keypoint tracks of each task given (default push_cube: one model per task), then
# 3 x 20 bank rollouts in both PD settings (clean, distract), paper and strict criteria, into
# results/pd/. The paper's preset is the GPU job: policy=point_policy.
#   PD_JOBS=2: the stand-in tracks rendered by 2 processes (synth jobs=2: the same files as one)
#   PD_EVAL="eval.executor=workers eval.workers=2": extra run.py overrides (the executor is out
#   of the config hash and named in every record)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
OUT=${PD_OUT:-results/pd}
DATA=${PD_DATA:-$HOME/.cache/roboreel/pd_table}
CKPT=${PD_CKPT:-checkpoints/pd_table}
TASKS=${*:-push_cube}
JOBS=${PD_JOBS:-1}
EVAL=${PD_EVAL:-}

for task in $TASKS; do
  $PY -m roboreel.demos synth task=$task condition=PD split=all jobs=$JOBS data.root=$DATA width=64 height=64 \
    cameras=front depth=false
  $PY train.py policy=point_policy_tiny suite=PD "train.tasks=[$task]" data.root=$DATA checkpoints_dir=$CKPT \
    logger=none train.threads=1
  for criterion in paper strict; do
    $PY run.py -m suite=PD policy=point_policy_tiny task=$task checkpoints_dir=$CKPT data.root=$DATA \
      task.criterion=$criterion results_dir=$OUT eval.progress_bar=false $EVAL
  done
done
$PY -m roboreel.results $OUT
