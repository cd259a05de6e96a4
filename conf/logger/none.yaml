# metrics.jsonl (and loss.png) in the run's own folder; nothing anywhere else.
_target_: roboreel.training.loggers.JsonlLogger
