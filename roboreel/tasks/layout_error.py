"""The tasks' own error, in a module of its own so that the scene's parts can raise it."""


class LayoutError(RuntimeError):
    """No collision-free layout was found for this seed: the seed is skipped, never used."""
