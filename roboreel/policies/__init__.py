"""Policies behind one interface; built from `conf/policy/*.yaml` via `_target_`."""

from roboreel.policies.base import Episode, Policy

__all__ = ["Episode", "Policy"]
