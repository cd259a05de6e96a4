#!/usr/bin/env bash
# The ten-task smoke table of the tiny learned baselines (issue 12): a few oracle trajectories
# and two training videos per task, both tiny presets trained on all ten tasks, then
#   python run.py -m suite=ND policy=vid2robot_tiny,uniskill_tiny eval.rollouts=2
# (3 runs x 2 rollouts a cell) into results/smoke/ND/table.tex, captioned as a smoke table.
# It checks plumbing over every task (data, training, checkpoints, batched evaluation,
# records, tables), not skill: tiny presets trained for 200 steps do not solve tasks.
# Its own data root, so the learning check's depth-less pick_cube data is left alone, and 64x64
# cameras throughout (data and training; the evaluation and its stand-in demos take the size
# from the checkpoints), so 3 x 2 rollouts of every task and both policies fit in well under an
# hour on two cores.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
DATA=${SMOKE_DATA:-$HOME/.cache/roboreel/smoke}
OUT=${SMOKE_OUT:-results/smoke}
N=${SMOKE_TRAJECTORIES:-2}
STEP=${1:-all}
export HF_HUB_OFFLINE=1
TASKS=$($PY -c "from roboreel.tasks import TASKS; print(' '.join(TASKS.names()))")
COMMON=(suite=ND data.root=$DATA logger=none 'train.demo_ids=[0,1]' checkpoints_dir=$DATA/checkpoints)

if [[ $STEP == all || $STEP == data ]]; then
  for t in $TASKS; do
    $PY -m roboreel.collect task=$t n=$N width=64 height=64 cameras=front,hand depth=true out=$DATA/robot/$t/ND
    $PY -m roboreel.demos synth task=$t condition=ND ids=0-1 cameras=front depth=true data.root=$DATA width=64 height=64
  done
fi
if [[ $STEP == all || $STEP == train ]]; then
  for p in vid2robot_tiny uniskill_tiny; do $PY train.py policy=$p "${COMMON[@]}"; done
fi
if [[ $STEP == all || $STEP == eval ]]; then
  $PY run.py -m suite=ND policy=vid2robot_tiny,uniskill_tiny eval.rollouts=2 data.root=$DATA \
    checkpoints_dir=$DATA/checkpoints eval.executor=workers eval.workers=2 results_dir=$OUT eval.progress_bar=false
fi
