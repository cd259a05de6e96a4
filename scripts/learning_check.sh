#!/usr/bin/env bash
# The learning check (issue 12): does a small Vid2Robot trained here beat random on pick_cube ND
# under the strict criterion, and does it need its cameras? Everything it writes lands in
# results/learning_check/. Its data lives in its own root, recorded at the preset's 64x64 (robot
# data and videos); the evaluation takes that size from the checkpoint (its cameras and any
# stand-in demo). Making the data is step `data` (~6 min here, not counted in the hour of training).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
OUT=results/learning_check
DATA=${LEARNING_CHECK_DATA:-$HOME/.cache/roboreel/lc64}
STEP=${1:-all}
keep_curves() {  # a training's curves and log beside the records of the step that trained it
  mkdir -p "$2" && cp "$1/metrics.jsonl" "$1/loss.png" "$2/"
}

if [[ $STEP == all || $STEP == data ]]; then    # 0. 100 oracle trajectories, 80 train + 20 eval stand-in videos
  $PY -m roboreel.collect task=pick_cube n=100 width=64 height=64 cameras=front,hand out=$DATA/robot/pick_cube/ND
  $PY -m roboreel.demos synth task=pick_cube condition=ND ids=0-99 cameras=front data.root=$DATA width=64 height=64
fi

if [[ $STEP == all || $STEP == train ]]; then   # 1. the cpu preset on 100 trajectories (15k steps, 51.5 min here)
  $PY train.py policy=vid2robot_cpu suite=ND 'train.tasks=[pick_cube]' logger=none train.threads=2 data.root=$DATA train.overwrite=${OVERWRITE:-false}
  keep_curves checkpoints/vid2robot_cpu/ND $OUT/vid2robot_cpu
fi
if [[ $STEP == all || $STEP == eval ]]; then    # 2. 3 x 20 bank rollouts, strict: the policy, blank cameras, random
  $PY run.py -m suite=ND task=pick_cube policy=vid2robot_cpu,vid2robot_cpu_blind task.criterion=strict \
    eval.executor=workers eval.workers=2 results_dir=$OUT eval.progress_bar=false data.root=$DATA
  # random has no checkpoint to take sizes from: named, they keep its committed records' config hash
  $PY run.py -m suite=ND task=pick_cube policy=random task.criterion=strict eval.executor=workers eval.workers=2 \
    results_dir=$OUT eval.progress_bar=false data.root=$DATA env.camera_width=64 env.camera_height=64 \
    demos.synth.width=64 demos.synth.height=64 'demos.synth.cameras=[front]'
fi
if [[ $STEP == all || $STEP == overfit ]]; then # 3. no escape: 10 trajectories overfit, redone from their own starts
  $PY -m roboreel.training.startbank "$DATA/robot/pick_cube/ND" $OUT/train_starts_bank n=10
  OVERFIT=${OVERFIT_OUT:-$OUT/overfit10_6k}   # where its records go (one folder per decoding)
  $PY train.py policy=vid2robot_cpu suite=ND 'train.tasks=[pick_cube]' logger=none train.threads=2 data.root=$DATA \
    train.max_episodes=10 train.steps=${OVERFIT_STEPS:-6000} train.out_dir=checkpoints/vid2robot_cpu_overfit10_6k/ND \
    train.overwrite=${OVERWRITE:-false}
  keep_curves checkpoints/vid2robot_cpu_overfit10_6k/ND ${OVERFIT}_curves
  for decoding in argmax expectation; do  # the preset decodes by expectation; argmax is the paper's
    $PY run.py suite=ND task=pick_cube policy=vid2robot_cpu task.criterion=strict policy.model.decoding=$decoding \
      policy.checkpoint=checkpoints/vid2robot_cpu_overfit10_6k/ND/last.pt bank.data_dir=$OUT/train_starts_bank \
      eval.rollouts=10 results_dir=${OVERFIT}_$decoding eval.progress_bar=false data.root=$DATA
  done
fi
