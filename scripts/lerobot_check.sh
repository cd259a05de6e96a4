#!/usr/bin/env bash
# LeRobot both ways (issue 41): ACT trained by LeRobot's own `lerobot-train` on our export of
# pick_cube ND (its first 80 trajectories at 64x64, front + hand), then evaluated by run.py
# 3 x 20 strict on pick_cube ND, paired and shuffled (ACT reads no video: the ¶ is expected).
# Its records, training log and table land in results/lerobot_check/, beside the learning
# check's vid2robot_cpu and random records on the same bank. Steps: data / train / eval / table.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
OUT=results/lerobot_check
# The observation check's data root (scripts/observation_check.sh data): pick_cube's robot data at
# 64x64 and both cube tasks' stand-in videos, which the shuffled cell shows.
DATA=${LEROBOT_CHECK_DATA:-$HOME/.cache/roboreel/obs64}
EXPORT=${LEROBOT_CHECK_EXPORT:-$HOME/.cache/roboreel/lerobot_check/pick_cube-ND}
RUN_DIR=${LEROBOT_CHECK_RUN:-checkpoints/lerobot_check/act_cpu}
STEPS=${STEPS:-9000}
STEP=${1:-all}
export HF_HUB_OFFLINE=1

# ACT at a CPU size: LeRobot's defaults but dim_model 256 / feed-forward 1024 (19M parameters
# instead of 52M: 0.34 s a batch of 8 here instead of 1.3 s), a 1-second chunk at 30 Hz executed
# whole (LeRobot's default executes the whole chunk too), and no ImageNet backbone (nothing is
# downloadable here), so the backbone learns at the transformer's rate.
ACT=(--policy.type=act --policy.device=cpu --policy.push_to_hub=false --policy.pretrained_backbone_weights=null
     --policy.dim_model=256 --policy.dim_feedforward=1024 --policy.chunk_size=30 --policy.n_action_steps=30
     --policy.optimizer_lr=1e-4 --policy.optimizer_lr_backbone=1e-4)

if [[ $STEP == all || $STEP == data ]]; then    # 0. the export (1 min here)
  [[ -d $DATA/robot/pick_cube/ND ]] || scripts/observation_check.sh data
  $PY -m roboreel.collect export "$DATA/robot/pick_cube/ND" "$EXPORT" max_episodes=80
fi
if [[ $STEP == all || $STEP == train ]]; then   # 1. lerobot-train, batch 8, $STEPS steps (51 min here)
  mkdir -p $OUT/act_cpu
  .venv/bin/lerobot-train --dataset.repo_id=roboreel/pick_cube-ND --dataset.root="$EXPORT" "${ACT[@]}" \
    --output_dir="$RUN_DIR" --steps=$STEPS --batch_size=8 --save_freq=$STEPS --log_freq=100 --num_workers=0 \
    --wandb.enable=false 2>&1 | grep --line-buffered -v '^Svt' | tee $OUT/act_cpu/train.log
fi
CKPT=$RUN_DIR/checkpoints/last/pretrained_model
if [[ $STEP == all || $STEP == eval ]]; then    # 2. 3 x 20 strict, paired and shown the push video
  $PY run.py -m suite=ND task=pick_cube policy=lerobot policy.pretrained=$CKPT task.criterion=strict \
    eval.demo=paired,shuffled 'eval.demo_pool=[pick_cube,push_cube]' eval.executor=workers eval.workers=2 \
    results_dir=$OUT eval.progress_bar=false data.root=$DATA
fi
if [[ $STEP == all || $STEP == table ]]; then   # 3. beside the learning check's rows on the same bank
  for row in vid2robot_cpu random; do  # their checkpoint and seeds are the learning check's: copied, not re-run
    mkdir -p $OUT/ND-strict/$row
    cp -r results/learning_check/attempt9_finger_proprio/ND-strict/$row/pick_cube $OUT/ND-strict/$row/
  done
  $PY -m roboreel.results $OUT
fi
