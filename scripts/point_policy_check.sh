#!/usr/bin/env bash
# PointPolicy's overfit check (issue 14): the tiny preset trained on 10 stand-in PD keypoint
# tracks of push_cube must redo them from their own start states (at least 8 of 10). Writes
# results/point_policy_check/: the records (paper and strict criteria), the start bank,
# the loss curve. About 10 minutes on one core here (the tracks: 1 min, training: 4 min).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
OUT=results/point_policy_check
DATA=${POINT_DATA:-$HOME/.cache/roboreel/point_policy_check}
CKPT=${POINT_CKPT:-checkpoints/point_policy_check}
IDS=0,1,2,3,4,5,6,7,8,9

$PY -m roboreel.demos synth task=push_cube condition=PD ids=0-9 data.root=$DATA width=64 height=64 cameras=front depth=false
$PY train.py policy=point_policy_tiny suite=PD 'train.tasks=[push_cube]' "train.demo_ids=[$IDS]" data.root=$DATA \
  checkpoints_dir=$CKPT logger=none train.threads=1
$PY -m roboreel.training.startbank demos $DATA/human push_cube PD $OUT/train_starts_bank n=10
for criterion in paper strict; do
  $PY run.py suite=PD suite.setting=clean task=push_cube policy=point_policy_tiny checkpoints_dir=$CKPT \
    data.root=$DATA bank.data_dir=$OUT/train_starts_bank eval.rollouts=10 eval.runs=1 task.criterion=$criterion \
    results_dir=$OUT eval.progress_bar=false
done
cp $CKPT/point_policy_tiny/PD/push_cube/metrics.jsonl $CKPT/point_policy_tiny/PD/push_cube/loss.png $OUT/ 2>/dev/null || true
$PY -m roboreel.results $OUT --runs 1 --rollouts 10
