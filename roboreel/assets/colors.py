"""The colours the paper names for its objects, as RGBA in [0, 1].

A builder's ``color`` argument takes either one of these names or an RGBA / RGB sequence
(a Hydra ``ListConfig`` works too), so a config can say ``color: dark_blue``.
"""

from __future__ import annotations

from collections.abc import Sequence

PALETTE: dict[str, tuple[float, float, float, float]] = {
    "grey": (0.45, 0.46, 0.48, 1.0),
    "light_grey": (0.72, 0.73, 0.75, 1.0),
    "dark_grey": (0.22, 0.22, 0.24, 1.0),
    "white": (0.93, 0.93, 0.92, 1.0),
    "black": (0.04, 0.04, 0.04, 1.0),
    "red": (0.80, 0.08, 0.08, 1.0),
    "dark_blue": (0.05, 0.10, 0.45, 1.0),
    "light_blue": (0.45, 0.72, 0.95, 1.0),
    "blue": (0.10, 0.30, 0.85, 1.0),
    "steel": (0.55, 0.56, 0.6, 1.0),
    "wicker": (0.66, 0.48, 0.28, 1.0),
    "elephant_grey": (0.55, 0.57, 0.62, 1.0),
    "yellow": (0.95, 0.82, 0.20, 1.0),
    "banana_brown": (0.35, 0.25, 0.10, 1.0),
    "orange": (0.98, 0.50, 0.05, 1.0),
    "leaf_green": (0.20, 0.50, 0.15, 1.0),
    "coke_red": (0.75, 0.03, 0.05, 1.0),
    "silver": (0.80, 0.80, 0.82, 1.0),
    "cream": (0.92, 0.90, 0.84, 1.0),
    "cardboard": (0.78, 0.65, 0.45, 1.0),
    "navy": (0.08, 0.12, 0.28, 1.0),
}


def rgba(color: str | Sequence[float]) -> list[float]:
    """Resolve a palette name or an RGB(A) sequence to a 4-element RGBA list.

    Args:
        color: A name in ``PALETTE`` or a sequence of 3 or 4 floats in [0, 1].

    Returns:
        ``[r, g, b, a]``.

    Raises:
        KeyError: An unknown colour name (the message lists the known ones).
    """
    if isinstance(color, str):
        if color not in PALETTE:
            raise KeyError(f"unknown colour {color!r}; known: {', '.join(sorted(PALETTE))}")
        return list(PALETTE[color])
    values = [float(c) for c in color]
    if len(values) == 3:
        values.append(1.0)
    if len(values) != 4:
        raise ValueError(f"a colour needs 3 or 4 components, got {values}")
    return values
