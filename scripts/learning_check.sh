#!/usr/bin/env bash
# The learning check (issue 12): does a small Vid2Robot trained here beat random on pick_cube ND
# under the strict criterion, and does it need its cameras? Everything it writes lands in
# results/learning_check/. Data generation (not counted in the hour of training):
#   python -m roboreel.collect task=pick_cube n=100 width=224 height=224 cameras=front,hand
#   python -m roboreel.demos synth task=pick_cube condition=ND ids=0-79
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
OUT=results/learning_check
DATA=${ROBOREEL_DATA:-$HOME/.cache/roboreel/data}
STEP=${1:-all}

if [[ $STEP == all || $STEP == train ]]; then   # 1. the cpu preset on 100 trajectories (~45 min here)
  $PY train.py policy=vid2robot_cpu suite=ND 'train.tasks=[pick_cube]' logger=none train.threads=2
fi
if [[ $STEP == all || $STEP == eval ]]; then    # 2. 3 x 20 bank rollouts, strict: the policy, blank cameras, random
  $PY run.py -m suite=ND task=pick_cube policy=vid2robot_cpu,vid2robot_cpu_blind,random task.criterion=strict \
    eval.executor=workers eval.workers=2 results_dir=$OUT eval.progress_bar=false
fi
if [[ $STEP == all || $STEP == overfit ]]; then # 3. no escape: 10 trajectories overfit, redone from their own starts
  $PY -m roboreel.training.startbank "$DATA/robot/pick_cube/ND" $OUT/train_starts_bank n=10
  $PY train.py policy=vid2robot_cpu suite=ND 'train.tasks=[pick_cube]' logger=none train.threads=2 \
    train.max_episodes=10 train.steps=${OVERFIT_STEPS:-6000} train.out_dir=checkpoints/vid2robot_cpu_overfit10_6k/ND
  for decoding in argmax expectation; do  # the preset decodes by expectation; argmax is the paper's
    $PY run.py suite=ND task=pick_cube policy=vid2robot_cpu task.criterion=strict policy.model.decoding=$decoding \
      policy.checkpoint=checkpoints/vid2robot_cpu_overfit10_6k/ND/last.pt bank.data_dir=$OUT/train_starts_bank \
      eval.rollouts=10 results_dir=$OUT/overfit10_6k_$decoding eval.progress_bar=false
  done
fi
for d in checkpoints/vid2robot_cpu/ND checkpoints/vid2robot_cpu_overfit10_6k/ND; do  # curves and logs beside the records
  [[ -f $d/metrics.jsonl ]] && mkdir -p $OUT/$(basename $(dirname $d)) && cp $d/metrics.jsonl $d/loss.png $OUT/$(basename $(dirname $d))/
done
