#!/usr/bin/env bash
# The observation check (issue 39): one policy, two tasks from the same start (pick_cube and
# push_cube share their scenes), and only the video says which. Its records, curves, probes and
# tables land in results/observation_check/. The data live in their own root at 64x64 (robot
# front + hand, human videos front); the evaluation takes its sizes from the checkpoint.
#   scripts/observation_check.sh [data|train|probe|eval|all|tiny|single_task]
# tiny: the tiny UniSkill and vid_pi05_uniform rows on the same two tasks and check (no target;
# UniSkill without its depth channel: the check's data are RGB).
# single_task: the learning check's recipe (pick_cube alone, a policy never asked to watch) shown
# the push video on the pick bank: the ¶ this check must give it.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
OUT=results/observation_check
DATA=${OBSERVATION_CHECK_DATA:-$HOME/.cache/roboreel/obs64}
POLICY=${POLICY:-vid2robot_cpu_watch}
STEPS=${STEPS:-15000}
STEP=${1:-all}
CKPT=checkpoints/$POLICY/ND/last.pt
TASKS=(pick_cube push_cube)

if [[ $STEP == all || $STEP == data ]]; then    # 0. 100 oracle trajectories a task (the same seeds), videos 0-99
  for t in "${TASKS[@]}"; do
    $PY -m roboreel.collect task=$t n=100 width=64 height=64 cameras=front,hand out=$DATA/robot/$t/ND &
  done
  wait
  for t in "${TASKS[@]}"; do
    $PY -m roboreel.demos synth task=$t condition=ND ids=0-99 cameras=front data.root=$DATA width=64 height=64 &
  done
  wait
fi
if [[ $STEP == all || $STEP == train ]]; then   # 1. both tasks, one model (2 cores; at most 2 hours)
  $PY train.py policy=$POLICY suite=ND 'train.tasks=[pick_cube,push_cube]' train.steps=$STEPS logger=none \
    train.threads=2 data.root=$DATA train.overwrite=${OVERWRITE:-false}
  mkdir -p $OUT/$POLICY && cp checkpoints/$POLICY/ND/metrics.jsonl checkpoints/$POLICY/ND/loss.png $OUT/$POLICY/
fi
if [[ $STEP == all || $STEP == probe ]]; then   # 2. does the action read the prompt? (teacher-forced; first decisions)
  $PY scripts/probe_prompt.py $CKPT --data-root $DATA --out $OUT/$POLICY/probe.txt
fi
if [[ $STEP == all || $STEP == eval ]]; then    # 3. 3 x 20 strict on each task's bank: paired, shuffled, blank; random
  $PY run.py -m suite=ND task=pick_cube,push_cube policy=$POLICY task.criterion=strict eval.demo=paired,shuffled,blank \
    'benchmark_tasks="pick_cube,push_cube"' eval.executor=workers eval.workers=2 results_dir=$OUT/$POLICY \
    eval.progress_bar=false data.root=$DATA
  $PY run.py -m suite=ND task=pick_cube,push_cube policy=random task.criterion=strict \
    'benchmark_tasks="pick_cube,push_cube"' eval.executor=workers eval.workers=2 results_dir=$OUT/$POLICY \
    eval.progress_bar=false data.root=$DATA
fi
if [[ $STEP == tiny ]]; then                    # 4. the tiny rows, trained on both tasks, through the same check
  UNISKILL=(policy.net.isd.use_depth=false)
  $PY train.py policy=uniskill_tiny suite=ND 'train.tasks=[pick_cube,push_cube]' logger=none train.threads=2 \
    data.root=$DATA "${UNISKILL[@]}" train.overwrite=${OVERWRITE:-false}
  $PY train.py policy=vid_pi05_uniform_tiny suite=ND 'train.tasks=[pick_cube,push_cube]' logger=none train.threads=2 \
    data.root=$DATA train.overwrite=${OVERWRITE:-false}
  for p in uniskill_tiny vid_pi05_uniform_tiny; do
    extra=(); [[ $p == uniskill_tiny ]] && extra=("${UNISKILL[@]}")
    $PY run.py -m suite=ND task=pick_cube,push_cube policy=$p task.criterion=strict eval.demo=paired,shuffled,blank \
      'benchmark_tasks="pick_cube,push_cube"' eval.executor=workers eval.workers=2 results_dir=$OUT/tiny \
      eval.progress_bar=false data.root=$DATA "${extra[@]}"
  done
  $PY run.py -m suite=ND task=pick_cube,push_cube policy=random task.criterion=strict \
    'benchmark_tasks="pick_cube,push_cube"' eval.executor=workers eval.workers=2 results_dir=$OUT/tiny \
    eval.progress_bar=false data.root=$DATA
fi
if [[ $STEP == single_task ]]; then             # 5. the learning check's checkpoint, shown the other task's video
  SINGLE=$OUT/single_task
  $PY train.py policy=vid2robot_cpu suite=ND 'train.tasks=[pick_cube]' logger=none train.threads=2 data.root=$DATA \
    train.overwrite=${OVERWRITE:-false}
  mkdir -p $SINGLE && cp checkpoints/vid2robot_cpu/ND/metrics.jsonl checkpoints/vid2robot_cpu/ND/loss.png $SINGLE/
  for p in vid2robot_cpu random; do
    demo=(eval.demo=paired); [[ $p == vid2robot_cpu ]] && demo=(eval.demo=paired,shuffled)
    $PY run.py -m suite=ND task=pick_cube policy=$p task.criterion=strict "${demo[@]}" 'eval.demo_pool=[pick_cube,push_cube]' \
      eval.executor=workers eval.workers=2 results_dir=$SINGLE eval.progress_bar=false data.root=$DATA
  done
  $PY -m roboreel.results $SINGLE
fi
