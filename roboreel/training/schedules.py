"""Learning-rate schedules the learners share, as `LambdaLR` factors of the base rate."""

from __future__ import annotations

import math


def warmup_cosine(warmup: int, steps: int, lr: float, min_lr: float):
    """A linear warm-up over `warmup` steps, then a cosine from `lr` down to `min_lr` at `steps`.

    Returns:
        ``step -> factor`` for ``torch.optim.lr_scheduler.LambdaLR`` (the rate is ``lr * factor``).
    """
    def factor(step: int) -> float:
        if step < warmup:
            return (step + 1) / warmup
        progress = min(1.0, (step - warmup) / max(1, steps - warmup))
        return (min_lr + (lr - min_lr) * 0.5 * (1 + math.cos(math.pi * progress))) / lr

    return factor
