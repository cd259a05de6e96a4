"""RoboReel: the benchmark runner for robot learning from observation.

`roboreel.run(cfg)` runs one evaluation run of one cell (task x suite x policy);
`python run.py -m ...` sweeps them with Hydra and aggregates the tables.
"""

__version__ = "0.1.0"


def run(cfg):
    """Run one Hydra job (one evaluation run of one cell); see `roboreel.runner.run`."""
    from roboreel.runner import run as _run

    return _run(cfg)
