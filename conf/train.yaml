# train.py: one training run of a learned policy on a suite's training set (SPEC section 5).
#   python train.py policy=vid2robot suite=ND            # writes checkpoints/vid2robot/ND/last.pt
defaults:
  - roboreel_train_schema
  - suite: ND
  - policy: vid2robot
  - train: default
  - logger: wandb
  - vlm: default
  - _self_

checkpoints_dir: checkpoints
data:
  root: ~/.cache/roboreel/data   # robot data under <root>/robot, human videos under <root>/human

hydra:
  job:
    chdir: false
  sweeper:
    params: null   # a suite's sweep (tasks x runs) is run.py's; train.py -m sweeps what its command line says
  run:
    dir: ${train.out_dir}/hydra/${now:%Y%m%d-%H%M%S}
