# Weights & Biases, offline unless WANDB_MODE says otherwise (its files in the run's folder).
_target_: roboreel.training.loggers.WandbLogger
project: roboreel
mode: ${oc.env:WANDB_MODE,offline}
entity: null
name: ${policy.name}-${suite.name}
