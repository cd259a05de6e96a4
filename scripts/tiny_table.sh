#!/usr/bin/env bash
# A paper table's tiny sweep end to end on a CPU (issue 15), each step resumable:
#   scripts/tiny_table.sh ND [data|train|eval|all]
# data:  a few oracle robot trajectories and two training videos per task (64x64, front+hand, depth),
#        into the sweep's data root (~/.cache/roboreel/tiny);
# train: the sweep's learned rows (their tiny presets) on all ten tasks, into checkpoints/tiny/
#        (a row that needs a VLM endpoint fails here, says so, and its cells are footnoted);
# eval:  python run.py -m +sweep=<suite>_tiny hydra/launcher=submitit_local (3 runs x 2 rollouts a cell).
set -uo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
SUITE=${1:?usage: scripts/tiny_table.sh ND|WD|ED|PD [data|train|eval|all]}
STEP=${2:-all}
SWEEP=${SUITE}_tiny
export HF_HUB_OFFLINE=1
read -r DATA CKPT TRAIN_COND ROWS < <($PY - "$SWEEP" <<'PY'
import sys
from hydra import compose, initialize_config_dir
from pathlib import Path
from roboreel.config import register_configs
register_configs()
with initialize_config_dir(config_dir=str(Path("conf").resolve()), version_base="1.3"):
    cfg = compose("config", overrides=[f"+sweep={sys.argv[1]}"])
learned = [r for r in cfg.sweep.rows if r.endswith("_tiny")]
print(Path(cfg.data.root).expanduser(), cfg.checkpoints_dir, cfg.suite.train_condition, ",".join(learned))
PY
)
TASKS=$($PY -c "from roboreel.tasks import TASKS; print(' '.join(TASKS.names()))")
N=${TINY_TRAJECTORIES:-2}
if [[ $STEP == all || $STEP == data ]] && [[ $TRAIN_COND != PD ]]; then
  for t in $TASKS; do
    $PY -m roboreel.collect task=$t n=$N width=64 height=64 cameras=front,hand depth=true out=$DATA/robot/$t/$TRAIN_COND
    $PY -m roboreel.demos synth task=$t condition=$TRAIN_COND ids=0-1 cameras=front depth=true data.root=$DATA width=64 height=64
  done
fi
if [[ $STEP == all || $STEP == train ]]; then
  for p in ${ROWS//,/ }; do
    $PY train.py policy=$p suite=$TRAIN_COND data.root=$DATA checkpoints_dir=$CKPT logger=none 'train.demo_ids=[0,1]' \
      || echo "[tiny_table] $p did not train (see above); its cells will say why"
  done
fi
if [[ $STEP == all || $STEP == eval ]]; then
  $PY run.py -m +sweep=$SWEEP hydra/launcher=submitit_local eval.progress_bar=false results_dir=${TINY_OUT:-results/tiny}
fi
