# Weights & Biases, offline unless WANDB_MODE says otherwise (its files in the run's folder: wandb/).
# train.py: one wandb run named `name`. run.py: one wandb run per evaluation run, named
# <label>/<policy>/<task>/run<K> and grouped by its cell, under <results_dir>/<label>/<policy>/<task>/wandb/.
_target_: roboreel.training.loggers.WandbLogger
project: roboreel
mode: ${oc.env:WANDB_MODE,offline}
entity: null
name: ${policy.name}-${suite.name}
