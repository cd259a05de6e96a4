"""The evaluation protocol: a run's (bank entry, demo) pairs, the rollout loop, the records."""
