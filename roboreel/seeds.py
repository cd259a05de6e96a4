"""Disjoint seed ranges, so no evaluation start ever leaks into training data or demos."""

BANK_SEED_START = 1_000_000          # evaluation banks: entry j attempted seeds from here on
TRAIN_SEED_START = 2_000_000         # paired robot data (oracle trajectories for training)
DEMO_SEED_START = 3_000_000          # stand-in human demonstrations
SEED_RANGE = 1_000_000               # each range is this wide


def in_range(seed: int, start: int) -> bool:
    """Whether `seed` lies in the range that begins at `start`."""
    return start <= seed < start + SEED_RANGE
