"""Policies behind one contract; built from `conf/policy/*.yaml` via `_target_`."""

from roboreel.policies.base import EnvSpec, Episode, PerEnvPolicy, Policy, SimplePolicy, as_batched

__all__ = ["EnvSpec", "Episode", "PerEnvPolicy", "Policy", "SimplePolicy", "as_batched"]
