# train.py: metrics.jsonl (and loss.png) in the run's own folder; nothing anywhere else.
# run.py: nothing beyond the run file.
_target_: roboreel.training.loggers.JsonlLogger
