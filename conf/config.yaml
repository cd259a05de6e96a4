# RoboReel: one Hydra job = one evaluation run (eval.run) of one cell (task x suite x policy).
# `python run.py -m` sweeps the suite's tasks x runs (set in conf/suite/<name>.yaml) and
# aggregates the suite's table at the end.
defaults:
  - roboreel_schema
  - task: pick_cube
  - suite: ND
  - policy: oracle
  - eval: default
  - vlm: default
  - logger: none
  - _self_

# The ten tasks every suite sweeps (a comma list: Hydra's sweep syntax); task=... narrows it.
benchmark_tasks: bowl_in_plate,close_drawer,empty_basket,open_lid,pick_cube,press_toaster,push_cube,stack_cups,toys_in_basket,toys_in_drawer

results_dir: runs           # records: <results_dir>/<suite label>/<policy>/<task>/run<K>.jsonl (git-ignored;
                            # results/ holds only the committed evidence: results/README.md)
checkpoints_dir: checkpoints  # learned policies: <checkpoints_dir>/<policy>/<train condition>/last.pt (train.py)
train_seed: 0               # which training run learned rows evaluate: seed S reads <train condition>/seedS/last.pt
                            # (python train.py train.seed=S) and records under <results_dir>/seedS/
overwrite: false            # true: move a run file made with another config aside (kept as .bak)

env:
  _target_: roboreel.tasks.make_env
  camera_width: null        # null: the size of the robot data the policy's checkpoint was trained on,
  camera_height: null       # else 224 (roboreel.protocol.visuals); a size named that differs is refused
  robot_visuals: auto       # auto: low-poly visuals on a CPU (fast rendering), full meshes with CUDA

bank:
  _target_: roboreel.banks.EvaluationBank
  data_dir: null            # null: the banks shipped in roboreel/banks/data
  verify: true

data:
  root: ~/.cache/roboreel/data   # the human-video dataset lives under <root>/human
  generate_missing: true         # render stand-in evaluation demos when the real ones are absent

demos:
  _target_: roboreel.protocol.demos.eval_demos
  root: ${data.root}/human
  generate_missing: ${data.generate_missing}
  cameras: [front]
  # Stand-ins for missing demos; null: the size and cameras of the human videos the policy's
  # checkpoint was trained on, else 128x128 from every rig camera (roboreel.protocol.visuals).
  synth: {width: null, height: null, cameras: null, depth: true}

hydra:
  job:
    chdir: false
  run:
    dir: outputs/${suite.name}/${policy.name}/${task.id}/run${eval.run}/${now:%Y%m%d-%H%M%S}
  sweep:
    dir: multirun/${now:%Y%m%d-%H%M%S}
    subdir: ${suite.name}-${policy.name}-${task.id}-run${eval.run}${oc.select:suite.setting,""}
  callbacks:
    aggregate:
      _target_: roboreel.callbacks.AggregateTables
